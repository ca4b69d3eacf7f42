// Unit and in-process tests of the bus: digests, validation, the test
// pattern, QoS file equivalence, and every message type crossing every vendor
// pair inside one process over real loopback sockets.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include "bus/bus.hpp"
#include "bus/digest.hpp"
#include "bus/pattern.hpp"
#include "bus/qos.hpp"
#include "bus/status.hpp"
#include "bus/stream.hpp"
#include "bus/validate.hpp"
#include "support/process.hpp"

using namespace hipode;
using namespace std::chrono_literals;

namespace {

bus::BusConfig config_for(bus::Vendor vendor, uint32_t domain) {
  bus::BusConfig c = bus::BusConfig::from_environment();
  c.vendor = vendor;
  c.domain_id = domain;
  c.network = bus::Network::Loopback;
  return c;
}

msg::TransitionBatch pattern_batch(uint64_t first = 0, uint32_t count = 8) {
  msg::TransitionBatch b;
  b.stream = "real";
  bus::fill_pattern(b, 42, first, count, 11, 3);
  b.digest = bus::payload_digest(b);
  return b;
}

bus::BatchExpectation expect_hopper() {
  bus::BatchExpectation e;
  e.stream = "real";
  e.obs_dim = 11;
  e.action_dim = 3;
  return e;
}

}  // namespace

TEST(Digest, ChangesWithAnyBitAndWithSeq) {
  msg::TransitionBatch b = pattern_batch();
  const uint64_t d = bus::payload_digest(b);
  msg::TransitionBatch flipped = b;
  uint32_t bits;
  std::memcpy(&bits, &flipped.next_obs[5], 4);
  bits ^= 1u;
  std::memcpy(&flipped.next_obs[5], &bits, 4);
  EXPECT_NE(bus::payload_digest(flipped), d);
  msg::TransitionBatch reseq = b;
  reseq.seq = 1;
  EXPECT_NE(bus::payload_digest(reseq), d);
  msg::TransitionBatch resent = b;
  resent.retransmission = true;  // not part of the content
  EXPECT_EQ(bus::payload_digest(resent), d);
}

TEST(Validate, AcceptsAGoodBatch) { EXPECT_EQ(bus::validate_batch(pattern_batch(), expect_hopper()), ""); }

TEST(Validate, NamesWrongDimensions) {
  msg::TransitionBatch b;
  b.stream = "real";
  bus::fill_pattern(b, 1, 0, 4, 17, 6);
  b.digest = bus::payload_digest(b);
  EXPECT_EQ(bus::validate_batch(b, expect_hopper()), "obs_dim 17, expected 11");
}

TEST(Validate, NamesNaNAndInfWithTheirPlace) {
  msg::TransitionBatch b = pattern_batch();
  b.obs[3 * 11 + 4] = NAN;
  b.digest = bus::payload_digest(b);
  EXPECT_EQ(bus::validate_batch(b, expect_hopper()), "NaN in 'obs' at transition 3, component 4");
  b = pattern_batch();
  b.rewards[6] = -INFINITY;
  b.digest = bus::payload_digest(b);
  EXPECT_EQ(bus::validate_batch(b, expect_hopper()), "Inf in 'rewards' at transition 6, component 0");
}

TEST(Validate, CatchesCorruptionShortArraysAndForeignStreams) {
  msg::TransitionBatch b = pattern_batch();
  b.actions[0] += 1.0f;  // digest no longer matches
  EXPECT_NE(bus::validate_batch(b, expect_hopper()).find("digest"), std::string::npos);
  b = pattern_batch();
  b.rewards.pop_back();
  EXPECT_NE(bus::validate_batch(b, expect_hopper()).find("'rewards' has 7 values, expected 8"), std::string::npos);
  b = pattern_batch();
  b.stream = "synthetic";
  EXPECT_NE(bus::validate_batch(b, expect_hopper()).find("foreign"), std::string::npos);
}

TEST(Pattern, IsFiniteDeterministicAndChecked) {
  msg::TransitionBatch a = pattern_batch(1000, 64), b = pattern_batch(1000, 64);
  EXPECT_EQ(bus::check_pattern(a, 42), "");
  EXPECT_EQ(std::memcmp(a.obs.data(), b.obs.data(), a.obs.size() * 4), 0);
  for (float v : a.obs) ASSERT_TRUE(std::isfinite(v));
  EXPECT_NE(bus::check_pattern(a, 43), "");
  a.step_ids[3] += 1;
  EXPECT_NE(bus::check_pattern(a, 42).find("step_ids"), std::string::npos);
}

TEST(Qos, VendorFilesAreEquivalent) {
  const bus::BusConfig config = config_for(bus::Vendor::FastDDS, 90);
  const bus::QosProfiles cyclone = bus::load_qos_yaml(config.qos_dir + "/cyclone-qos.yaml");
  const bus::QosProfiles fast = bus::load_fastdds_profiles(config);
  for (const char* name : bus::kProfileNames) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(cyclone.count(name));
    ASSERT_TRUE(fast.count(name));
    EXPECT_EQ(bus::compare(fast.at(name).writer, cyclone.at(name).writer), "")
        << "writer: fast " << fast.at(name).writer.describe() << " cyclone " << cyclone.at(name).writer.describe();
    EXPECT_EQ(bus::compare(fast.at(name).reader, cyclone.at(name).reader), "")
        << "reader: fast " << fast.at(name).reader.describe() << " cyclone " << cyclone.at(name).reader.describe();
  }
}

TEST(Qos, BadProfileFileIsAClearError) {
  const std::string path = hipode::testing::make_log_dir("Qos.BadProfileFileIsAClearError") + "/bad-qos.yaml";
  std::ofstream(path) << "profiles:\n  stream_data:\n    writer: {reliability: sometimes}\n    reader: {}\n";
  try {
    bus::load_qos_yaml(path);
    FAIL() << "no error";
  } catch (const bus::BusError& e) {
    EXPECT_NE(std::string(e.what()).find("reliability 'sometimes'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("stream_data"), std::string::npos) << e.what();
  }
}

TEST(Qos, HoldIsAWriterSettingOfAtMostASecond) {
  const bus::BusConfig config = config_for(bus::Vendor::Cyclone, 90);
  EXPECT_GT(bus::load_qos_yaml(config.qos_dir + "/cyclone-qos.yaml").at("stream_data").writer.hold.count(), 0)
      << "the shipped stream_data writer packs small batches (docs/bus.md)";
  const std::string dir = hipode::testing::make_log_dir("Qos.HoldIsAWriterSettingOfAtMostASecond");
  const auto error_of = [&](const std::string& writer, const std::string& reader) -> std::string {
    const std::string path = dir + "/hold-qos.yaml";
    std::ofstream(path) << "profiles:\n  stream_data:\n    writer: {" << writer << "}\n    reader: {" << reader << "}\n";
    try {
      bus::load_qos_yaml(path);
    } catch (const bus::BusError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of("", "hold_ms: 5").find("hold_ms is a writer setting"), std::string::npos);
  EXPECT_NE(error_of("hold_ms: 5000", "").find("hold_ms 5000 is not 0..1000"), std::string::npos);
  EXPECT_EQ(error_of("hold_ms: 5", "").find("hold_ms"), std::string::npos);  // fails later: profiles missing
}

// ---- Cyclone's write batching: a held sample goes out within its hold, others at once ----

namespace {

// A copy of deploy/qos (in `dir`) whose cyclone-qos.yaml `edit` changes.
std::string qos_copy(const std::string& from, const std::string& dir, const std::function<void(std::string&)>& edit) {
  std::filesystem::create_directories(dir);
  for (const auto& entry : std::filesystem::directory_iterator(from))
    std::filesystem::copy_file(entry.path(), dir + "/" + entry.path().filename().string(),
                               std::filesystem::copy_options::overwrite_existing);
  std::ifstream in(dir + "/cyclone-qos.yaml");
  std::string yaml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  edit(yaml);
  std::ofstream(dir + "/cyclone-qos.yaml") << yaml;
  return dir;
}

// ... whose best-effort `heartbeat` writer holds samples `hold_ms`: best effort has no heartbeat
// or repair that could send a held sample, so only the flushing does.
std::string qos_dir_with_heartbeat_hold(const std::string& from, const std::string& dir, int hold_ms) {
  return qos_copy(from, dir, [&](std::string& yaml) {
    const size_t writer = yaml.find("writer:", yaml.find("\n  heartbeat:"));
    const size_t end = yaml.find('}', writer);
    if (writer == std::string::npos || end == std::string::npos) throw std::runtime_error("no heartbeat writer in " + from);
    yaml.insert(end, ", hold_ms: " + std::to_string(hold_ms));
  });
}

// Writes one heartbeat at a time from Cyclone to a Fast DDS reader in this process (over the
// network, not Cyclone's local delivery), each after the one before arrived or was given up;
// returns how long the first one that arrived took from its write, or nullopt.
std::optional<std::chrono::milliseconds> lone_sample_delay(const std::string& qos_dir, uint32_t domain) {
  bus::BusConfig cyclone_config = config_for(bus::Vendor::Cyclone, domain);
  cyclone_config.qos_dir = qos_dir;  // Fast DDS reads the shipped profiles (once per process)
  auto cyclone = bus::make_participant(cyclone_config);
  auto fast = bus::make_participant(config_for(bus::Vendor::FastDDS, domain));
  auto reader = fast->reader<msg::Heartbeat>("t/lone", "heartbeat");
  auto writer = cyclone->writer<msg::Heartbeat>("t/lone", "heartbeat");
  const auto deadline = std::chrono::steady_clock::now() + 20s * hipode::testing::time_scale();
  while (writer.matched_readers() == 0 || reader.matched_writers() == 0) {
    if (std::chrono::steady_clock::now() > deadline) return std::nullopt;
    std::this_thread::sleep_for(10ms);
  }
  for (uint64_t i = 1; std::chrono::steady_clock::now() < deadline; ++i) {
    msg::Heartbeat beat;
    beat.stream = "lone";
    beat.writer_id = i;  // the key: one instance each
    const auto written = std::chrono::steady_clock::now();
    writer.write(beat);
    // Best effort: a sample sent before the reader is ready is lost, so a few may not come.
    const auto give_up = written + 2s * hipode::testing::time_scale();
    std::vector<msg::Heartbeat> got;
    while (got.empty() && std::chrono::steady_clock::now() < give_up) {
      reader.wait(5ms);
      reader.take(got);
    }
    if (!got.empty() && got.back().writer_id == i)
      return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - written);
  }
  return std::nullopt;
}

}  // namespace

TEST(CycloneWriteBatching, ALoneSampleOfAHoldingWriterGoesOutWhenItsHoldEnds) {
  const std::string dir = hipode::testing::make_log_dir("CycloneWriteBatching.ALoneSample");
  const std::string qos = qos_dir_with_heartbeat_hold(config_for(bus::Vendor::Cyclone, 74).qos_dir, dir + "/qos", 200);
  const auto delay = lone_sample_delay(qos, 74);
  ASSERT_TRUE(delay) << "a held sample never went out: nothing flushed it";
  EXPECT_GE(delay->count(), 190) << "sent before its hold ended: the writer did not hold it";
  EXPECT_LT(*delay, 1500ms * hipode::testing::time_scale());
}

TEST(CycloneWriteBatching, AWriterWithoutHoldSendsEachSampleAtOnce) {
  // Batching is on for the whole process; a writer that may not hold flushes every write.
  const auto delay = lone_sample_delay(config_for(bus::Vendor::Cyclone, 75).qos_dir, 75);
  ASSERT_TRUE(delay) << "a sample of a writer without hold stayed in its packet";
  EXPECT_LT(*delay, 1000ms * hipode::testing::time_scale());
}

TEST(CycloneWriteBatching, ASlowStreamOfAHoldingWriterIsNeverAskedForABatchStillHeld) {
  // A batch every 400 ms from a Cyclone writer holding 150 ms, to a Fast DDS reader (the network,
  // not Cyclone's local delivery). The writer's heartbeats (every 200 ms, never held) count what was
  // published: one counting a batch still held would make the reader, 400 ms after the last data
  // and so past its tail grace, ask for that batch as lost.
  const std::string dir = hipode::testing::make_log_dir("CycloneWriteBatching.ASlowStream");
  const std::string qos = qos_copy(config_for(bus::Vendor::Cyclone, 77).qos_dir, dir + "/qos", [](std::string& yaml) {
    const size_t at = yaml.find("hold_ms: 5}");
    if (at == std::string::npos) throw std::runtime_error("stream_data's writer has no hold_ms: 5 in cyclone-qos.yaml");
    yaml.replace(at, 11, "hold_ms: 150}");
  });
  {
    // Cyclone's own heartbeats (10 ms here) would have the reader ask DDS for a held sample, so
    // that nothing is held for long: 1 s, so that the holding is what is tested.
    std::ifstream in(qos + "/cyclone-loopback.xml");
    std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string shipped = "<HeartbeatInterval min=\"1ms\" minsched=\"2ms\">10ms</HeartbeatInterval>";
    const size_t at = xml.find(shipped);
    ASSERT_NE(at, std::string::npos) << "cyclone-loopback.xml's HeartbeatInterval changed";
    xml.replace(at, shipped.size(), "<HeartbeatInterval min=\"1s\" minsched=\"1s\">1s</HeartbeatInterval>");
    std::ofstream(qos + "/cyclone-loopback.xml") << xml;
  }
  bus::BusConfig cyclone_config = config_for(bus::Vendor::Cyclone, 77);
  cyclone_config.qos_dir = qos;
  auto cyclone = bus::make_participant(cyclone_config);
  auto fast = bus::make_participant(config_for(bus::Vendor::FastDDS, 77));
  bus::StreamWriterOptions wo;
  wo.obs_dim = 11;
  wo.action_dim = 3;
  bus::StreamReaderOptions ro;
  ro.obs_dim = 11;
  ro.action_dim = 3;
  ro.expected_writers = 1;
  bus::StreamReader reader(*fast, ro);
  bus::StreamWriter writer(*cyclone, wo);
  ASSERT_TRUE(writer.wait_for_matched_readers(1, 20s * hipode::testing::time_scale()));
  std::this_thread::sleep_for(500ms);  // matching is not readiness: let both sides see each other
  std::vector<msg::TransitionBatch> got;
  constexpr uint64_t kBatches = 8;
  for (uint64_t i = 0; i < kBatches; ++i) {
    msg::TransitionBatch b = writer.recycled_batch();
    bus::fill_pattern(b, 3, i * 4, 4, 11, 3);
    writer.publish(std::move(b));
    const auto next = std::chrono::steady_clock::now() + 400ms;
    while (std::chrono::steady_clock::now() < next) reader.poll(got, 20ms);
  }
  writer.finish();
  const auto deadline = std::chrono::steady_clock::now() + 20s * hipode::testing::time_scale();
  while (!reader.complete() && std::chrono::steady_clock::now() < deadline) reader.poll(got, 20ms);
  const bus::StreamReport report = reader.report();
  ASSERT_TRUE(reader.complete()) << report.to_json().dump();
  EXPECT_EQ(got.size(), kBatches);
  EXPECT_EQ(report.writers[0].replay_requests, 0u) << "asked for a batch still held: " << report.to_json().dump();
  EXPECT_EQ(writer.batches_resent(), 0u);
}

TEST(CycloneWriteBatching, AReaderThatKeepsItsSamplesGivesEachBatchItsOwnSizeAndNames) {
  // The reader's samples keep their arrays from take to take: a small batch after a big one, a
  // short name after a long one, must come out at their own sizes.
  auto p = bus::make_participant(config_for(bus::Vendor::Cyclone, 76));
  auto reader = p->reader<msg::TransitionBatch>("t/sizes", "stream_data");
  auto writer = p->writer<msg::TransitionBatch>("t/sizes", "stream_data");
  msg::TransitionBatch big = pattern_batch(0, 300), small = pattern_batch(300, 3);
  big.writer_name = "a-writer-name-longer-than-any-short-string-buffer";
  small.writer_name = "w";
  const auto deadline = std::chrono::steady_clock::now() + 20s * hipode::testing::time_scale();
  std::vector<msg::TransitionBatch> got;
  for (int round = 0; round < 3; ++round) {
    writer.write(big);
    writer.write(small);
  }
  while (got.size() < 6 && std::chrono::steady_clock::now() < deadline) {
    reader.wait(50ms);
    reader.take(got);
  }
  ASSERT_EQ(got.size(), 6u);
  for (size_t i = 0; i < got.size(); ++i) {
    const msg::TransitionBatch& want = i % 2 ? small : big;
    SCOPED_TRACE(i);
    EXPECT_EQ(got[i].count, want.count);
    EXPECT_EQ(got[i].obs.size(), want.obs.size());
    EXPECT_EQ(got[i].writer_name, want.writer_name);
    EXPECT_EQ(bus::payload_digest(got[i]), want.digest);
  }
}

// ---- every message type across every vendor pair, in one process ----------------

struct VendorPair {
  bus::Vendor writer, reader;
  uint32_t domain;
};

void PrintTo(const VendorPair& p, std::ostream* os) {
  *os << bus::to_string(p.writer) << " -> " << bus::to_string(p.reader) << " (domain " << p.domain << ")";
}

class CrossVendor : public ::testing::TestWithParam<VendorPair> {};

template <class T>
T roundtrip(bus::Participant& w, bus::Participant& r, const std::string& topic, const std::string& profile,
            const T& message) {
  auto reader = r.reader<T>(topic, profile);
  auto writer = w.writer<T>(topic, profile);
  const auto deadline = std::chrono::steady_clock::now() + 20s * hipode::testing::time_scale();
  while (writer.matched_readers() == 0 || reader.matched_writers() == 0) {
    if (std::chrono::steady_clock::now() > deadline) throw std::runtime_error("no match on " + topic);
    std::this_thread::sleep_for(10ms);
  }
  std::vector<T> got;
  // Matching is not readiness: write until the reader has one (keyed types keep the last).
  while (got.empty()) {
    if (std::chrono::steady_clock::now() > deadline) throw std::runtime_error("nothing received on " + topic);
    writer.write(message);
    reader.wait(200ms);
    reader.take(got);
  }
  return got.front();
}

TEST_P(CrossVendor, EveryMessageTypeArrivesIntact) {
  const VendorPair p = GetParam();
  auto w = bus::make_participant(config_for(p.writer, p.domain));
  auto r = p.writer == p.reader ? nullptr : bus::make_participant(config_for(p.reader, p.domain));
  bus::Participant& rp = r ? *r : *w;

  msg::TransitionBatch b = pattern_batch(77, 5);
  b.writer_id = 0xfeedfacecafebeefull;
  b.writer_name = "augment/shard1";
  b.incarnation = 1765900000123456789ull;
  b.seq = 12;
  b.retransmission = true;
  b.origin = msg::Origin::Synthetic;
  b.generator_id = "hipode/shard1/v3";
  b.digest = bus::payload_digest(b);
  msg::TransitionBatch got = roundtrip(*w, rp, "t/batch", "stream_data", b);
  EXPECT_EQ(got.writer_id, b.writer_id);
  EXPECT_EQ(got.seq, 12u);
  EXPECT_EQ(got.writer_name, "augment/shard1");
  EXPECT_EQ(got.incarnation, b.incarnation);
  EXPECT_TRUE(got.retransmission);
  EXPECT_EQ(got.origin, msg::Origin::Synthetic);
  EXPECT_EQ(got.generator_id, "hipode/shard1/v3");
  EXPECT_EQ(got.digest, b.digest);
  EXPECT_EQ(bus::payload_digest(got), b.digest);  // every array bit-exact
  EXPECT_EQ(bus::check_pattern(got, 42), "");

  msg::DatasetDescription d{"real", "hopper", "hopper-medium", "file.hdf5", 11, 3, 1000000, 2186, 2,
                            std::vector<float>(11, 0.5f), std::vector<float>(11, 2.0f), 3.1f, 0.9f};
  msg::DatasetDescription gd = roundtrip(*w, rp, "t/description", "stream_control", d);
  EXPECT_EQ(gd.dataset, "hopper-medium");
  EXPECT_EQ(gd.transition_count, 1000000u);
  EXPECT_EQ(gd.writer_count, 2u);
  EXPECT_EQ(gd.obs_std, d.obs_std);
  EXPECT_EQ(gd.reward_std, 0.9f);

  msg::EndOfStream e{"real", 99, "produce/shard0", 1765900000000000042ull, msg::StreamStatus::Aborted, "file truncated at row 512", 7, 1792, 123456789, true};
  msg::EndOfStream ge = roundtrip(*w, rp, "t/end", "stream_control", e);
  EXPECT_EQ(ge.status, msg::StreamStatus::Aborted);
  EXPECT_EQ(ge.incarnation, e.incarnation);
  EXPECT_EQ(ge.reason, e.reason);
  EXPECT_EQ(ge.stream_digest, 123456789u);
  EXPECT_TRUE(ge.described);

  msg::ReaderFeedback f{"real", 99, 5, "learn/td3bc", {{0, 4}, {9, 9}}, false, 17, 2, 3};
  msg::ReaderFeedback gf = roundtrip(*w, rp, "t/feedback", "stream_feedback", f);
  EXPECT_EQ(gf.missing, f.missing);
  EXPECT_EQ(gf.reader_name, "learn/td3bc");
  EXPECT_EQ(gf.batches_rejected, 2u);
  EXPECT_EQ(gf.batches_repaired, 3u);

  msg::LearnerReport lr{"td3bc-0", "td3bc", 5000, 1000, 200, 1500.5f, 20.25f, 46.9f, 50.1f, {"critic_loss", "actor_loss"}, {0.5f, -2.0f}};
  msg::LearnerReport glr = roundtrip(*w, rp, "t/report", "status", lr);
  EXPECT_EQ(glr.metric_names, lr.metric_names);
  EXPECT_EQ(glr.metric_values, lr.metric_values);
  EXPECT_EQ(glr.normalized_score, 46.9f);

  msg::ComponentStatus cs{"augment/shard1", "augmenter", "cyclone", 1234, msg::ComponentState::Running, "epoch 3", 10, 20, 30,
                          {"real"}, {"synthetic", "synthetic-b"}, {"accepted", "value_lift"}, {360311.0, 0.125}};
  msg::ComponentStatus gcs = roundtrip(*w, rp, "t/status", "status", cs);
  EXPECT_EQ(gcs.state, msg::ComponentState::Running);
  EXPECT_EQ(gcs.detail, "epoch 3");
  EXPECT_EQ(gcs.reads, cs.reads);
  EXPECT_EQ(gcs.writes, cs.writes);
  EXPECT_EQ(gcs.metric_names, cs.metric_names);
  EXPECT_EQ(gcs.metric_values, cs.metric_values);

  msg::Heartbeat hb{"real", 99, "x", 1765900000000000007ull, 10, 2560, 3, 42, {7, 8}, {{4, 6}}, 5};
  msg::Heartbeat ghb = roundtrip(*w, rp, "t/heartbeat", "heartbeat", hb);
  EXPECT_EQ(ghb.transitions_published, 2560u);
  EXPECT_EQ(ghb.incarnation, hb.incarnation);
  EXPECT_EQ(ghb.replay_floor, 3u);
  EXPECT_EQ(ghb.complete_readers, (std::vector<uint64_t>{7, 8}));
  EXPECT_EQ(ghb.unavailable, (std::vector<msg::SeqRange>{{4, 6}}));
  EXPECT_EQ(ghb.batches_resent, 5u);
}

INSTANTIATE_TEST_SUITE_P(Pairs, CrossVendor,
                         ::testing::Values(VendorPair{bus::Vendor::FastDDS, bus::Vendor::FastDDS, 91},
                                           VendorPair{bus::Vendor::Cyclone, bus::Vendor::Cyclone, 92},
                                           VendorPair{bus::Vendor::FastDDS, bus::Vendor::Cyclone, 93},
                                           VendorPair{bus::Vendor::Cyclone, bus::Vendor::FastDDS, 94}),
                         [](const auto& info) {
                           return std::string(bus::to_string(info.param.writer)) + "_to_" +
                                  bus::to_string(info.param.reader);
                         });

// ---- stream accounting in one process ----------------------------------------------

struct StreamRun {
  bus::StreamReport report;
  std::vector<msg::TransitionBatch> received;
  uint64_t resent = 0;
  size_t complete_readers = 0;
  std::string readers;  // StreamWriter::readers_text()
};

// Publishes `batches` pattern batches of `size` (seed 3) with `wo` from
// `writer_side`, receives them on `reader_side`, and returns what the reader
// saw once it is done (or after 30 s).
StreamRun run_stream(bus::Participant& writer_side, bus::Participant& reader_side, bus::StreamWriterOptions wo,
                     uint64_t batches, uint32_t size) {
  wo.obs_dim = 11;
  wo.action_dim = 3;
  bus::StreamReaderOptions ro;
  ro.obs_dim = 11;
  ro.action_dim = 3;
  bus::StreamReader reader(reader_side, ro);
  bus::StreamWriter writer(writer_side, wo);
  StreamRun run;
  if (!writer.wait_for_matched_readers(1, 20s)) {
    ADD_FAILURE() << "reader never matched";
    return run;
  }
  for (uint64_t i = 0; i < batches; ++i) {
    msg::TransitionBatch b = writer.recycled_batch();
    bus::fill_pattern(b, 3, i * size, size, 11, 3);
    writer.publish(std::move(b));
  }
  writer.finish();
  const auto deadline = std::chrono::steady_clock::now() + 30s * hipode::testing::time_scale();
  while (!reader.done() && std::chrono::steady_clock::now() < deadline) reader.poll(run.received, 20ms);
  run.report = reader.report();
  run.resent = writer.batches_resent();
  run.complete_readers = writer.wait_for_complete_readers(1, run.report.complete ? 10s : 0s);
  run.readers = writer.readers_text();
  return run;
}

// What a run of 50 pattern batches of 16, five of them dropped on their first send, ends with:
// every batch once, bit-exact, after at least five retransmissions, and the writer told so.
void expect_dropped_batches_repaired(const StreamRun& run) {
  ASSERT_TRUE(run.report.complete) << run.report.to_json().dump(2);
  EXPECT_EQ(run.report.transitions_accepted, 800u);
  EXPECT_GE(run.report.writers.at(0).retransmissions, 5u);
  EXPECT_GE(run.resent, 5u);
  std::set<uint64_t> seqs;
  for (const auto& b : run.received) {
    seqs.insert(b.seq);
    EXPECT_EQ(bus::check_pattern(b, 3), "");
  }
  EXPECT_EQ(seqs.size(), 50u);
  EXPECT_EQ(run.complete_readers, 1u);
  EXPECT_EQ(run.readers, "complete: reader; asked for replays, not complete: none");
}

TEST(StreamInProcess, LostBatchesAreFoundAndRepairedBeforeTheConsumerSeesTheEnd) {
  auto fast = bus::make_participant(config_for(bus::Vendor::FastDDS, 95));
  auto cyclone = bus::make_participant(config_for(bus::Vendor::Cyclone, 95));
  bus::StreamWriterOptions wo;
  wo.drop_first_send = {0, 5, 6, 7, 49};  // a head, a middle block and the tail
  expect_dropped_batches_repaired(run_stream(*fast, *cyclone, wo, 50, 16));
}

// The in-process bus (bus/inprocess_backend.cpp): stages of one process on it, as on DDS.
TEST(InProcessBus, EveryReaderOfTheTopicAndDomainGetsEverySampleAndLateJoinersTheWindow) {
  auto a = bus::make_participant(config_for(bus::Vendor::InProcess, 5));
  auto b = bus::make_participant(config_for(bus::Vendor::InProcess, 5));
  auto elsewhere = bus::make_participant(config_for(bus::Vendor::InProcess, 6));
  EXPECT_EQ(a->vendor(), bus::Vendor::InProcess);
  EXPECT_STREQ(bus::to_string(a->vendor()), "inprocess");
  auto beats = a->writer<msg::Heartbeat>("t/heartbeat", "heartbeat");
  auto first = b->reader<msg::Heartbeat>("t/heartbeat", "heartbeat");
  auto second = b->reader<msg::Heartbeat>("t/heartbeat", "heartbeat");
  auto other_domain = elsewhere->reader<msg::Heartbeat>("t/heartbeat", "heartbeat");
  EXPECT_EQ(beats.matched_readers(), 2u);
  EXPECT_EQ(first.matched_writers(), 1u);
  for (uint64_t i = 1; i <= 3; ++i) {
    msg::Heartbeat h;
    h.writer_id = 7;
    h.batches_published = i;
    beats.write(h);
  }
  EXPECT_TRUE(beats.wait_for_acknowledgments(1s));
  std::vector<msg::Heartbeat> got1, got2, got3;
  ASSERT_TRUE(first.wait(1s));
  EXPECT_EQ(first.take(got1), 3u);
  EXPECT_EQ(second.take(got2), 3u);
  EXPECT_EQ(got2.back().batches_published, 3u);
  EXPECT_FALSE(other_domain.wait(50ms)) << "another domain hears nothing";
  // Volatile: a reader that joins later gets nothing old; transient-local (status): the last one.
  auto late = b->reader<msg::Heartbeat>("t/heartbeat", "heartbeat");
  EXPECT_EQ(late.take(got3), 0u);
  auto statuses = a->writer<msg::ComponentStatus>("t/status", "status");
  msg::ComponentStatus st;
  st.component_name = "x";
  st.detail = "old";
  statuses.write(st);
  st.detail = "new";
  statuses.write(st);
  auto late_status = b->reader<msg::ComponentStatus>("t/status", "status");
  std::vector<msg::ComponentStatus> got_status;
  late_status.take(got_status);
  ASSERT_FALSE(got_status.empty());
  EXPECT_EQ(got_status.back().detail, "new");
  // One topic, one type; readers and writers that go away are no longer matched.
  EXPECT_THROW(b->reader<msg::ComponentStatus>("t/heartbeat", "heartbeat"), bus::BusError);
  { auto gone = b->reader<msg::Heartbeat>("t/heartbeat", "heartbeat"); }
  EXPECT_EQ(beats.matched_readers(), 3u);
  // Not a vendor an executable takes, and no security.
  bus::BusConfig secured = config_for(bus::Vendor::InProcess, 5);
  secured.security_dir = "/nonexistent";
  EXPECT_THROW(bus::make_participant(secured), bus::BusError);
}

// Which domains another process's ephemeral socket can hear (bus.hpp): with Linux's default
// ephemeral range 32768-60999, domains 102 to 214.
TEST(DomainPorts, TheDomainsInsideTheEphemeralRangeAreTheOnesNamed) {
  EXPECT_EQ(bus::domain_ports(0).first, 7400);
  EXPECT_EQ(bus::domain_ports(0).last, 7473);
  EXPECT_EQ(bus::domain_ports(139).first, 42150);
  const bus::PortSpan linux_default{32768, 60999};
  std::vector<uint32_t> inside;
  for (uint32_t d = 0; d <= 232; ++d)
    if (bus::overlaps(bus::domain_ports(d), linux_default)) inside.push_back(d);
  ASSERT_FALSE(inside.empty());
  EXPECT_EQ(inside.front(), 102u);
  EXPECT_EQ(inside.back(), 214u);
  EXPECT_EQ(inside.size(), 113u);
  // The suite's own namespace (deploy/test.sh) keeps them below every domain.
  const auto here = bus::ephemeral_ports();
  ASSERT_TRUE(here.has_value());
  EXPECT_LE(here->first, here->last);
}

// A stage that ends before a status reader of the other vendor discovered it: its last word waits
// for the readers hipode-launch says the pipeline has (HIPODE_STATUS_READERS), and the late reader
// gets it though the stage's participant is gone right after; with none coming, the wait is
// bounded. Both directions: a Fast DDS reader matched late to a Cyclone writer did not get the
// transient-local history before the writer went (bus::deliver_last_word writes it again).
TEST(StatusPublisher, AFinalWordWaitsForTheExpectedReadersToMatch) {
  for (const auto& [writer_vendor, reader_vendor, domain] :
       {std::tuple{bus::Vendor::FastDDS, bus::Vendor::Cyclone, 84}, std::tuple{bus::Vendor::Cyclone, bus::Vendor::FastDDS, 85}}) {
    SCOPED_TRACE(std::string(bus::to_string(writer_vendor)) + " stage, " + bus::to_string(reader_vendor) + " reader");
    std::unique_ptr<bus::Participant> board;
    bus::Reader<msg::ComponentStatus> statuses;
    {
      auto stage = bus::make_participant(config_for(writer_vendor, domain));
      bus::StatusPublisher status(*stage, "produce/shard0", "producer");
      status.expected_readers = 1;
      status.final_match_timeout_ms = 20000;  // far above discovery under load: the test is that it stops at the match
      std::thread late([&] {
        std::this_thread::sleep_for(1s);
        board = bus::make_participant(config_for(reader_vendor, domain));
        statuses = board->reader<msg::ComponentStatus>(bus::kStatusTopic, "status");
      });
      const auto start = std::chrono::steady_clock::now();
      status.done("published 3000", 0, 3000);
      const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      late.join();
      EXPECT_GE(waited, 0.9) << "the last word did not wait for the reader";
      EXPECT_LT(waited, 19.0) << "the reader matched but the wait went on to its limit";
    }  // the stage's participant goes, as when its process exits
    std::vector<msg::ComponentStatus> got;
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    bool done = false;
    while (!done && std::chrono::steady_clock::now() < deadline) {
      got.clear();
      statuses.take(got);
      for (const auto& s : got) done |= s.component_name == "produce/shard0" && s.state == msg::ComponentState::Done;
      if (!done) std::this_thread::sleep_for(20ms);
    }
    EXPECT_TRUE(done) << "the late reader never got the final status";
  }

  auto stage = bus::make_participant(config_for(bus::Vendor::FastDDS, 84));
  bus::StatusPublisher alone(*stage, "nobody/listens", "tool");
  alone.expected_readers = 3;  // none matched, three expected: the wait ends at its limit
  alone.final_match_timeout_ms = 300;
  alone.final_ack_timeout_ms = 300;
  const auto t = std::chrono::steady_clock::now();
  alone.failed("gave up");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(), 3.0);
}

TEST(InProcessBus, AStreamIsAccountedAndRepairedAsOverDds) {
  auto writer_side = bus::make_participant(config_for(bus::Vendor::InProcess, 95));
  auto reader_side = bus::make_participant(config_for(bus::Vendor::InProcess, 95));
  bus::StreamWriterOptions wo;
  wo.drop_first_send = {0, 5, 6, 7, 49};  // lost on the way: found missing and repaired by feedback
  expect_dropped_batches_repaired(run_stream(*writer_side, *reader_side, wo, 50, 16));
}

TEST(StreamInProcess, ReplayCapacityLimitsRecoveryAndSaysSo) {
  auto participant = bus::make_participant(config_for(bus::Vendor::Cyclone, 96));
  bus::StreamWriterOptions wo;
  wo.replay_capacity = 4;    // keeps only the last four batches, and cannot make old ones again
  wo.drop_first_send = {1};  // lost, and gone from the writer by the time it is asked for
  const StreamRun run = run_stream(*participant, *participant, wo, 20, 4);
  EXPECT_TRUE(run.report.done);
  EXPECT_FALSE(run.report.complete);
  ASSERT_EQ(run.report.writers.size(), 1u);
  EXPECT_EQ(run.report.writers[0].state, bus::WriterState::Aborted);
  ASSERT_EQ(run.report.writers[0].unrecoverable.size(), 1u);
  EXPECT_EQ(run.report.writers[0].unrecoverable[0], (msg::SeqRange{1, 1}));
  EXPECT_EQ(run.report.transitions_accepted, 19u * 4u);
  // The heartbeat said seq 1 is gone: nothing asked for, nobody named.
  EXPECT_EQ(run.readers, "complete: none; asked for replays, not complete: none");
}

TEST(StreamInProcess, BatchesNoLongerKeptAreMadeAgainFromTheSource) {
  auto participant = bus::make_participant(config_for(bus::Vendor::FastDDS, 97));
  bus::StreamWriterOptions wo;
  wo.replay_capacity = 4;
  wo.drop_first_send = {1, 2};
  int regenerated = 0;
  wo.regenerate = [&](uint64_t first, uint32_t count, msg::TransitionBatch& out) {
    bus::fill_pattern(out, 3, first, count, 11, 3);
    ++regenerated;
    return true;
  };
  const StreamRun run = run_stream(*participant, *participant, wo, 20, 4);
  ASSERT_TRUE(run.report.complete) << run.report.to_json().dump(2);
  EXPECT_EQ(run.report.transitions_accepted, 80u);
  EXPECT_EQ(regenerated, 2);
  for (const auto& b : run.received) EXPECT_EQ(bus::check_pattern(b, 3), "");
}

TEST(StreamInProcess, ABatchTheSourceCannotMakeAgainIsReportedNotWaitedFor) {
  auto participant = bus::make_participant(config_for(bus::Vendor::Cyclone, 99));
  bus::StreamWriterOptions wo;
  wo.replay_capacity = 2;
  wo.drop_first_send = {3};
  wo.regenerate = [](uint64_t, uint32_t, msg::TransitionBatch&) { return false; };  // the file went away
  const auto start = std::chrono::steady_clock::now();
  const StreamRun run = run_stream(*participant, *participant, wo, 12, 4);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 8s * hipode::testing::time_scale()) << "waited for the writer timeout instead";
  EXPECT_TRUE(run.report.done);
  EXPECT_FALSE(run.report.complete);
  ASSERT_EQ(run.report.writers.size(), 1u);
  EXPECT_EQ(run.report.writers[0].state, bus::WriterState::Aborted);
  ASSERT_EQ(run.report.writers[0].unrecoverable.size(), 1u);
  EXPECT_EQ(run.report.writers[0].unrecoverable[0], (msg::SeqRange{3, 3}));
  EXPECT_EQ(run.report.transitions_accepted, 11u * 4u);
  // What the writer's "only 0 of 1 readers" error names: the reader that asked for seq 3.
  EXPECT_EQ(run.readers, "complete: none; asked for replays, not complete: reader");
}

// ---- a restarted writer: a newer incarnation of the same name supersedes the old one ------

// Publishes pattern batches 0..count-1 (8 transitions each, pattern `seed`) as incarnation `incarnation`
// of the writer "produce/shard0"; `finish` ends the stream, else the writer goes as a failing process's
// does (an aborted end record, saying its stage restarts).
void publish_incarnation(bus::Participant& participant, uint64_t incarnation, uint64_t count, bool finish,
                         uint64_t seed, bus::StreamReader& reader, std::vector<msg::TransitionBatch>& got,
                         uint64_t* writer_id = nullptr) {
  bus::StreamWriterOptions wo;
  wo.writer_name = "produce/shard0";
  wo.incarnation = incarnation;
  wo.restartable = true;
  wo.obs_dim = 11;
  wo.action_dim = 3;
  bus::StreamWriter writer(participant, wo);
  if (writer_id) *writer_id = writer.writer_id();
  ASSERT_TRUE(writer.wait_for_matched_readers(1, 20s));
  for (uint64_t seq = 0; seq < count; ++seq) {
    msg::TransitionBatch b = writer.recycled_batch();
    bus::fill_pattern(b, seed, seq * 8, 8, 11, 3);
    writer.publish(std::move(b));
  }
  if (finish) writer.finish();
  // Until the reader has what this incarnation sent (or 10 s): the old one's batches are in before it goes.
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < deadline) {
    reader.poll(got, 20ms);
    if (finish ? reader.done() : reader.report().transitions_accepted >= count * 8) break;
  }
}

// A reader of hopper-sized batches from one writer name (however many incarnations it has).
bus::StreamReaderOptions one_writer_reader() {
  bus::StreamReaderOptions ro;
  ro.obs_dim = 11;
  ro.action_dim = 3;
  ro.expected_writers = 1;
  return ro;
}

std::map<uint64_t, int> seq_counts(const std::vector<msg::TransitionBatch>& got) {
  std::map<uint64_t, int> n;
  for (const auto& b : got) ++n[b.seq];
  return n;
}

TEST(StreamInProcess, ARestartedWriterSupersedesItsOldIncarnationNothingTwiceNothingMissing) {
  auto fast = bus::make_participant(config_for(bus::Vendor::FastDDS, 114));
  auto cyclone = bus::make_participant(config_for(bus::Vendor::Cyclone, 114));
  bus::StreamReaderOptions ro = one_writer_reader();
  bus::StreamReader reader(*cyclone, ro);
  std::vector<msg::TransitionBatch> got;
  uint64_t old_id = 0, new_id = 0;
  publish_incarnation(*fast, 100, 25, false, 3, reader, got, &old_id);  // fails after 25 of 40
  ASSERT_EQ(got.size(), 25u);
  // Its aborted end record says it restarts: the reader waits for the next incarnation.
  for (int i = 0; i < 10; ++i) reader.poll(got, 20ms);
  EXPECT_FALSE(reader.done()) << reader.report().summary();
  // The restarted writer makes its stream again from the start, as a producer re-reading its file does.
  publish_incarnation(*fast, 200, 40, true, 3, reader, got, &new_id);
  const bus::StreamReport report = reader.report();
  ASSERT_TRUE(report.complete) << report.to_json().dump(2);
  EXPECT_EQ(report.transitions_accepted, 320u);
  EXPECT_EQ(report.superseded, 1u);
  const std::map<uint64_t, int> n = seq_counts(got);
  EXPECT_EQ(n.size(), 40u);
  for (const auto& [seq, times] : n) EXPECT_EQ(times, 1) << "seq " << seq;
  for (const auto& b : got) EXPECT_EQ(bus::check_pattern(b, 3), "") << "seq " << b.seq;
  ASSERT_EQ(report.writers.size(), 2u);
  for (const auto& w : report.writers) {
    if (w.writer_id == old_id) {
      EXPECT_EQ(w.state, bus::WriterState::Superseded);
      EXPECT_EQ(w.superseded_by, new_id);
      EXPECT_EQ(w.batches_accepted, 0u) << "its batches count for the new incarnation";
    } else {
      EXPECT_EQ(w.writer_id, new_id);
      EXPECT_EQ(w.state, bus::WriterState::Complete);
      EXPECT_TRUE(w.digest_ok);
      EXPECT_EQ(w.inherited_batches, 25u);
      EXPECT_EQ(w.batches_accepted, 40u);
      EXPECT_GE(w.duplicates, 25u);  // the new incarnation sent them again; they were not handed out twice
      EXPECT_EQ(w.conflicts, 0u);
    }
  }
  EXPECT_NE(report.summary().find("1 writer(s)"), std::string::npos) << report.summary();
}

// The old incarnation's batches come after the new one was seen (a slow path, a late joiner): they are
// the name's stream too, counted once, and the older writer never becomes the current one.
TEST(StreamInProcess, AnOlderIncarnationSeenLateIsSupersededAtOnce) {
  auto participant = bus::make_participant(config_for(bus::Vendor::Cyclone, 115));
  bus::StreamReaderOptions ro = one_writer_reader();
  bus::StreamReader reader(*participant, ro);
  std::vector<msg::TransitionBatch> got;
  // A raw writer stands for the dead old incarnation: its batches 0..9 written after the new one's first.
  auto raw = participant->writer<msg::TransitionBatch>(bus::StreamTopics::of("real").data, "stream_data");
  bus::StreamWriterOptions wo;
  wo.writer_name = "produce/shard0";
  wo.incarnation = 200;
  wo.obs_dim = 11;
  wo.action_dim = 3;
  for (uint64_t seq = 0; seq < 10; ++seq) wo.drop_first_send.insert(seq);  // the new one's first ten come by repair
  bus::StreamWriter writer(*participant, wo);
  ASSERT_TRUE(writer.wait_for_matched_readers(1, 20s));
  for (uint64_t seq = 0; seq < 20; ++seq) {
    msg::TransitionBatch b = writer.recycled_batch();
    bus::fill_pattern(b, 3, seq * 8, 8, 11, 3);
    writer.publish(std::move(b));
  }
  auto deadline = std::chrono::steady_clock::now() + 10s;
  while (reader.report().writers.empty() && std::chrono::steady_clock::now() < deadline) reader.poll(got, 20ms);
  for (uint64_t seq = 0; seq < 10; ++seq) {
    msg::TransitionBatch b;
    bus::fill_pattern(b, 3, seq * 8, 8, 11, 3);
    b.stream = "real";
    b.writer_id = 4242;
    b.writer_name = "produce/shard0";
    b.incarnation = 100;
    b.seq = seq;
    b.first_index = seq * 8;
    b.digest = bus::payload_digest(b);
    raw.write(b);
  }
  writer.finish();
  deadline = std::chrono::steady_clock::now() + 20s;
  while (!reader.done() && std::chrono::steady_clock::now() < deadline) reader.poll(got, 20ms);
  const bus::StreamReport report = reader.report();
  ASSERT_TRUE(report.complete) << report.to_json().dump(2);
  EXPECT_EQ(report.transitions_accepted, 160u);
  const std::map<uint64_t, int> n = seq_counts(got);
  EXPECT_EQ(n.size(), 20u);
  for (const auto& [seq, times] : n) EXPECT_EQ(times, 1) << "seq " << seq;
  for (const auto& w : report.writers)
    if (w.writer_id == 4242) EXPECT_EQ(w.state, bus::WriterState::Superseded);
}

// A writer that failed and said it restarts, but no next incarnation comes: aborted once it has been
// silent for writer_timeout, not before, and never a hang.
TEST(StreamInProcess, ARestartableWriterThatDoesNotComeBackIsAbortedAfterTheTimeout) {
  auto participant = bus::make_participant(config_for(bus::Vendor::Cyclone, 117));
  bus::StreamReaderOptions ro = one_writer_reader();
  ro.writer_timeout = 2s;
  bus::StreamReader reader(*participant, ro);
  std::vector<msg::TransitionBatch> got;
  publish_incarnation(*participant, 100, 10, false, 3, reader, got);
  const auto gone = std::chrono::steady_clock::now();
  while (!reader.done() && std::chrono::steady_clock::now() - gone < 10s) reader.poll(got, 20ms);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - gone).count();
  const bus::StreamReport report = reader.report();
  EXPECT_TRUE(report.done);
  EXPECT_FALSE(report.complete);
  EXPECT_GE(waited, 1.5) << "aborted before the next incarnation had its chance";
  EXPECT_LT(waited, 6.0);
  ASSERT_EQ(report.writers.size(), 1u);
  EXPECT_EQ(report.writers[0].state, bus::WriterState::Aborted);
}

// A reader that never heard its writer acknowledge its completion (the acknowledging heartbeats are
// best-effort, and a late joiner can have the whole stream before its heartbeat subscription
// matched) settles as soon as the writer has left, not writer_timeout later. Seen in a .ci/run
// (results/flakes/2026-12-25-8e14cbb-shardrestart.txt): a restarted augmenter shard waited the 10 s
// of its writer_timeout for hipode-produce, which had exited, and its learners gave its stream up.
TEST(StreamInProcess, AReaderSettlesAtOnceWithAWriterThatHasLeft) {
  for (const bus::Vendor vendor : {bus::Vendor::FastDDS, bus::Vendor::Cyclone}) {
    SCOPED_TRACE(bus::to_string(vendor));
    auto writer_side = bus::make_participant(config_for(vendor, 85));
    auto reader_side = bus::make_participant(config_for(vendor, 85));
    bus::StreamReaderOptions ro = one_writer_reader();
    ro.writer_timeout = 30s;
    bus::StreamReader reader(*reader_side, ro);
    {
      bus::StreamWriterOptions wo;
      wo.writer_name = "produce";
      wo.obs_dim = 11;
      wo.action_dim = 3;
      bus::StreamWriter writer(*writer_side, wo);
      ASSERT_TRUE(writer.wait_for_matched_readers(1, 20s));
      for (uint64_t seq = 0; seq < 6; ++seq) {
        msg::TransitionBatch b = writer.recycled_batch();
        bus::fill_pattern(b, 3, seq * 8, 8, 11, 3);
        writer.publish(std::move(b));
      }
      writer.finish();
      ASSERT_TRUE(writer.wait_for_delivery(10s)) << "the stream is in the reader's queue before the writer goes";
    }  // the writer goes without having heard the reader, whose notice will find no one
    writer_side.reset();
    std::vector<msg::TransitionBatch> got;
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (!reader.done() && std::chrono::steady_clock::now() < deadline) reader.poll(got, 20ms);
    ASSERT_TRUE(reader.complete()) << reader.report().summary();
    EXPECT_EQ(got.size(), 6u);
    const auto start = std::chrono::steady_clock::now();
    EXPECT_TRUE(reader.settle(ro.writer_timeout + 5s));
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(waited, 10.0) << "waited for a writer that had left (writer_timeout 30 s)";
  }
}

// Incarnations that make different batches under one seq cannot be one stream: said, never completed.
TEST(StreamInProcess, IncarnationsThatDifferAreAConflictNotAStream) {
  auto participant = bus::make_participant(config_for(bus::Vendor::FastDDS, 116));
  bus::StreamReaderOptions ro = one_writer_reader();
  bus::StreamReader reader(*participant, ro);
  std::vector<msg::TransitionBatch> got;
  publish_incarnation(*participant, 100, 10, false, 3, reader, got);
  publish_incarnation(*participant, 200, 20, true, 4, reader, got);  // another pattern: other data
  const bus::StreamReport report = reader.report();
  EXPECT_TRUE(report.done);
  EXPECT_FALSE(report.complete) << report.to_json().dump(2);
  const std::string errors = nlohmann::json(report.errors).dump();
  EXPECT_NE(errors.find("incarnations do not make the same stream"), std::string::npos) << errors;
  for (const auto& w : report.writers)
    if (w.state != bus::WriterState::Superseded) {
      EXPECT_EQ(w.state, bus::WriterState::Aborted);
      EXPECT_GE(w.conflicts, 1u);
    }
}

// Before its end record, a writer's stream ends where its heartbeat or its batches say, not where
// the reader's bitmap happens to end: 300 batches were once reported as "missing 300..511" (the
// bitmap doubles), and those 212 batches that never existed were asked for every second.
TEST(StreamInProcess, NothingIsMissingBeyondWhatTheWriterPublished) {
  auto participant = bus::make_participant(config_for(bus::Vendor::Cyclone, 86));
  bus::StreamWriterOptions wo;
  wo.obs_dim = 11;
  wo.action_dim = 3;
  bus::StreamReaderOptions ro;
  ro.obs_dim = 11;
  ro.action_dim = 3;
  bus::StreamReader reader(*participant, ro);
  bus::StreamWriter writer(*participant, wo);
  ASSERT_TRUE(writer.wait_for_matched_readers(1, 20s));
  for (uint64_t i = 0; i < 300; ++i) {
    msg::TransitionBatch b = writer.recycled_batch();
    bus::fill_pattern(b, 3, i * 4, 4, 11, 3);
    writer.publish(std::move(b));
  }
  // Every batch, and a heartbeat saying 300 were published (then the tail grace, 300 ms, has
  // passed too), with no end record.
  std::vector<msg::TransitionBatch> got;
  const auto deadline = std::chrono::steady_clock::now() + 20s * hipode::testing::time_scale();
  auto last_batch = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() < deadline &&
         (got.size() < 300 || std::chrono::steady_clock::now() - last_batch < 1500ms)) {
    if (reader.poll(got, 20ms)) last_batch = std::chrono::steady_clock::now();
  }
  const bus::StreamReport report = reader.report();
  ASSERT_EQ(got.size(), 300u);
  ASSERT_EQ(report.writers.size(), 1u);
  EXPECT_EQ(report.writers[0].state, bus::WriterState::Receiving);
  EXPECT_TRUE(report.writers[0].missing.empty()) << report.to_json().dump();
  EXPECT_EQ(report.writers[0].replay_requests, 0u) << "asked for batches never published";
  EXPECT_EQ(writer.replay_requests(), 0u);
}

TEST(StreamInProcess, ForeignAndGarbageBatchesAreCountedNotFatal) {
  auto participant = bus::make_participant(config_for(bus::Vendor::Cyclone, 98));
  bus::StreamReaderOptions ro;
  ro.obs_dim = 11;
  ro.action_dim = 3;
  bus::StreamReader reader(*participant, ro);
  // A raw writer on the stream's topic, bypassing StreamWriter.
  auto raw = participant->writer<msg::TransitionBatch>(bus::StreamTopics::of("real").data, "stream_data");
  msg::TransitionBatch other = pattern_batch();
  other.stream = "synthetic";  // another stream's batch on this topic
  other.writer_id = 5;
  msg::TransitionBatch wild = pattern_batch();
  wild.writer_id = 6;
  wild.seq = uint64_t{1} << 50;  // would be a petabyte bitmap if trusted
  const auto deadline = std::chrono::steady_clock::now() + 10s * hipode::testing::time_scale();
  std::vector<msg::TransitionBatch> got;
  while (reader.report().foreign < 2 && std::chrono::steady_clock::now() < deadline) {
    raw.write(other);
    raw.write(wild);
    reader.poll(got, 50ms);
  }
  const bus::StreamReport report = reader.report();
  EXPECT_GE(report.foreign, 2u);
  EXPECT_TRUE(got.empty());
  const std::string errors = nlohmann::json(report.errors).dump();
  EXPECT_NE(errors.find("stream 'synthetic'"), std::string::npos) << errors;
  EXPECT_NE(errors.find("implausible seq"), std::string::npos) << errors;
}

// A writer built from the IDL alone: a description saying 11 / 3, and right after it a batch of
// 17 / 3 with a valid digest and its end record. The reader takes the batch before the description
// exists; the batch waits for it and is rejected. Five fresh streams, each in its own reader.
TEST(StreamInProcess, ABatchIsNeverAcceptedBeforeItsDimsCanBeChecked) {
  auto participant = bus::make_participant(config_for(bus::Vendor::Cyclone, 88));
  for (int attempt = 0; attempt < 5; ++attempt) {
    const std::string stream = "foreign" + std::to_string(attempt);
    const auto topics = bus::StreamTopics::of(stream);
    bus::StreamReaderOptions ro;
    ro.stream = stream;
    bus::StreamReader reader(*participant, ro);
    auto data = participant->writer<msg::TransitionBatch>(topics.data, "stream_data");
    auto description = participant->writer<msg::DatasetDescription>(topics.description, "stream_control");
    auto end = participant->writer<msg::EndOfStream>(topics.end, "stream_control");
    msg::DatasetDescription d;
    d.stream = stream;
    d.task = "hopper";
    d.obs_dim = 11;
    d.action_dim = 3;
    d.writer_count = 1;
    msg::TransitionBatch b;
    bus::fill_pattern(b, 1, 0, 8, 17, 3);
    b.stream = stream;
    b.writer_id = 77;
    b.writer_name = "foreign";
    b.seq = 0;
    b.digest = bus::payload_digest(b);
    msg::EndOfStream e;
    e.stream = stream;
    e.writer_id = 77;
    e.writer_name = "foreign";
    e.status = msg::StreamStatus::Complete;
    e.batch_count = 1;
    e.transition_count = 8;
    e.stream_digest = b.digest;
    e.described = true;
    // The data first, taken by the reader before any description exists; the description and the end
    // record only after that (a reader of another vendor can see them in this order).
    data.write(b);
    std::vector<msg::TransitionBatch> got;
    const auto deadline = std::chrono::steady_clock::now() + 10s * hipode::testing::time_scale();
    while (reader.report().writers.empty() && std::chrono::steady_clock::now() < deadline) reader.poll(got, 20ms);
    ASSERT_FALSE(reader.report().writers.empty()) << "the batch never arrived";
    description.write(d);
    end.write(e);
    while (!reader.done() && std::chrono::steady_clock::now() < deadline) reader.poll(got, 20ms);
    const bus::StreamReport report = reader.report();
    EXPECT_TRUE(got.empty()) << "attempt " << attempt << ": a batch of 17 dims was accepted: " << report.summary();
    EXPECT_EQ(report.batches_rejected, 1u) << report.to_json().dump(2);
    EXPECT_FALSE(report.dims_unchecked);
    EXPECT_TRUE(report.done) << report.summary();  // complete counts it too: every batch accounted, one rejected
    const std::string errors = nlohmann::json(report.errors).dump();
    EXPECT_NE(errors.find("batch 0 rejected"), std::string::npos) << errors;
  }
}

// Nobody describes the stream: its batches wait out the grace, then are taken, the report saying
// their dims went unchecked.
TEST(StreamInProcess, AnUndescribedStreamIsTakenAfterTheGraceAndSaysSo) {
  auto participant = bus::make_participant(config_for(bus::Vendor::FastDDS, 89));
  bus::StreamReaderOptions ro;
  ro.stream = "undescribed";
  ro.description_grace = 300ms;
  bus::StreamReader reader(*participant, ro);
  bus::StreamWriterOptions wo;
  wo.stream = "undescribed";
  wo.obs_dim = 11;
  wo.action_dim = 3;
  bus::StreamWriter writer(*participant, wo);
  ASSERT_TRUE(writer.wait_for_matched_readers(1, 20s));
  for (uint64_t i = 0; i < 4; ++i) {
    msg::TransitionBatch b = writer.recycled_batch();
    bus::fill_pattern(b, 3, i * 8, 8, 11, 3);
    writer.publish(std::move(b));
  }
  writer.finish();
  std::vector<msg::TransitionBatch> got;
  const auto start = std::chrono::steady_clock::now();
  bool held_seen = false;
  while (!reader.done() && std::chrono::steady_clock::now() < start + 10s) {
    reader.poll(got, 20ms);
    held_seen |= reader.report().batches_held > 0;
  }
  const bus::StreamReport report = reader.report();
  EXPECT_TRUE(held_seen) << "the batches were never held";
  EXPECT_TRUE(report.complete) << report.to_json().dump(2);
  EXPECT_EQ(got.size(), 4u);
  EXPECT_TRUE(report.dims_unchecked);
  EXPECT_NE(report.summary().find("dimensions unchecked"), std::string::npos) << report.summary();
}

// A writer that jumps from seq 0 to 5, sends its end record (8 batches) and falls silent: the
// report names what is missing and keeps the end record's counts.
TEST(StreamInProcess, ASeqJumpThenSilenceIsReportedWithTheEndRecordsCounts) {
  auto participant = bus::make_participant(config_for(bus::Vendor::Cyclone, 87));
  bus::StreamReaderOptions ro;
  ro.stream = "jump";
  ro.obs_dim = 11;
  ro.action_dim = 3;
  ro.writer_timeout = 800ms;
  bus::StreamReader reader(*participant, ro);
  const auto topics = bus::StreamTopics::of("jump");
  auto data = participant->writer<msg::TransitionBatch>(topics.data, "stream_data");
  auto end = participant->writer<msg::EndOfStream>(topics.end, "stream_control");
  uint64_t digests = 0;
  for (uint64_t seq : {0, 5}) {
    msg::TransitionBatch b;
    bus::fill_pattern(b, 1, seq * 8, 8, 11, 3);
    b.stream = "jump";
    b.writer_id = 91;
    b.writer_name = "jumper";
    b.seq = seq;
    b.digest = bus::payload_digest(b);
    digests += b.digest;
    data.write(b);
  }
  msg::EndOfStream e;
  e.stream = "jump";
  e.writer_id = 91;
  e.writer_name = "jumper";
  e.batch_count = 8;
  e.transition_count = 64;
  e.stream_digest = digests;
  end.write(e);
  std::vector<msg::TransitionBatch> got;
  const auto deadline = std::chrono::steady_clock::now() + 10s * hipode::testing::time_scale();
  while (!reader.done() && std::chrono::steady_clock::now() < deadline) reader.poll(got, 20ms);
  const bus::StreamReport report = reader.report();
  ASSERT_TRUE(report.done) << report.summary();
  EXPECT_FALSE(report.complete);
  ASSERT_EQ(report.writers.size(), 1u);
  EXPECT_EQ(report.writers[0].state, bus::WriterState::Lost);
  EXPECT_EQ(report.writers[0].expected_batches, std::optional<uint64_t>(8));
  EXPECT_EQ(report.writers[0].expected_transitions, std::optional<uint64_t>(64));
  const std::string errors = nlohmann::json(report.errors).dump();
  EXPECT_NE(errors.find("lost after 2 batches of the 8 its end record counts; missing seqs 1..4, 6..7"), std::string::npos)
      << errors;
  EXPECT_EQ(report.to_json()["writers"][0]["expected_batches"], 8);
}

// A payload that is not CDR (its encapsulation's first byte not 0) or is cut short: dropped by the
// Fast DDS backend's type support, not thrown through take() (fastddsgen 2.9 lets BadParamException
// out; a learner died of it once under loss and reordering, Hosts.PipelineOverLossyLinks).
TEST(FastDdsTypes, APayloadThatIsNotCdrIsDroppedNotThrown) {
  for (const auto type : {bus::MessageType::TransitionBatch, bus::MessageType::Heartbeat, bus::MessageType::ReaderFeedback,
                          bus::MessageType::EndOfStream, bus::MessageType::ComponentStatus}) {
    EXPECT_FALSE(bus::fastdds_payload_decodes(type, {0x07, 0x01, 0x00, 0x00, 0xff, 0xff, 0xff, 0xff}));
    EXPECT_FALSE(bus::fastdds_payload_decodes(type, {0x00, 0x01, 0x00, 0x00, 0x10}));   // CDR, then cut short
    EXPECT_FALSE(bus::fastdds_payload_decodes(type, {}));
  }
}
