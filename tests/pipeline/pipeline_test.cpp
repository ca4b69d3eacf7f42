// The data pipeline as whole processes: hipode-produce (sharded, either DDS vendor) ->
// hipode-record, bit-exact; bad files refused before anything is published; a producer
// killed or interrupted mid-stream leaves the recorder reporting it and exiting 1;
// hipode-collect is deterministic by seed, on file and on the bus. Source files are made
// here with common/data (random-policy hopper episodes). Each test has its own DDS domain.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <H5Cpp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <regex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "actors/rollout.hpp"
#include "data/d4rl_hdf5.hpp"
#include "data/row_provenance.hpp"
#include "nn/learners/td3_bc.hpp"
#include "streaming/dataset_stream.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"

using hipode::testing::make_log_dir;
using hipode::testing::Process;
using namespace hipode::testing;
using nlohmann::json;
using namespace hipode;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

const std::string kProduce = std::string(HIPODE_BIN_DIR) + "/hipode-produce";
const std::string kRecord = std::string(HIPODE_BIN_DIR) + "/hipode-record";
const std::string kCollect = std::string(HIPODE_BIN_DIR) + "/hipode-collect";
const std::string kSendPattern = std::string(HIPODE_BIN_DIR) + "/hipode-send-pattern";

// Shared source files, made once for the whole binary.
struct Sources {
  std::string dir, hopper;  // 3000 transitions
  data::Dataset hopper_rows;
};
const Sources& sources() {
  static const Sources s = [] {
    Sources out;
    out.dir = make_log_dir("PipelineSources-" + std::to_string(::getpid()));
    out.hopper = out.dir + "/hopper-random-3000.hdf5";
    out.hopper_rows = random_hopper(3000, 11);
    data::write_d4rl(out.hopper, out.hopper_rows);
    return out;
  }();
  return s;
}

template <class T>
bool same_bits(const std::vector<T>& a, size_t row_a, const std::vector<T>& b, size_t row_b, size_t width) {
  return std::memcmp(a.data() + row_a * width, b.data() + row_b * width, width * sizeof(T)) == 0;
}

// Row a of `got` equals row b of `want` in every D4RL array, bit for bit.
::testing::AssertionResult same_row(const data::Dataset& got, size_t a, const data::Dataset& want, size_t b) {
  const size_t obs = want.shape.observation_dim, act = want.shape.action_dim;
  if (!same_bits(got.observations, a, want.observations, b, obs)) return ::testing::AssertionFailure() << "observations";
  if (!same_bits(got.actions, a, want.actions, b, act)) return ::testing::AssertionFailure() << "actions";
  if (!same_bits(got.next_observations, a, want.next_observations, b, obs))
    return ::testing::AssertionFailure() << "next_observations";
  if (!same_bits(got.rewards, a, want.rewards, b, 1)) return ::testing::AssertionFailure() << "rewards";
  if (got.terminals[a] != want.terminals[b]) return ::testing::AssertionFailure() << "terminals";
  if (got.timeouts[a] != want.timeouts[b]) return ::testing::AssertionFailure() << "timeouts";
  return ::testing::AssertionSuccess();
}

// Rows of a recorded file back in source order: by (episode_id, step_id) from its provenance.
std::vector<size_t> source_order(const data::RowProvenance& p) {
  std::vector<size_t> order(p.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::sort(order.begin(), order.end(), [&](size_t x, size_t y) {
    return std::pair{p.episode_id[x], p.step_id[x]} < std::pair{p.episode_id[y], p.step_id[y]};
  });
  return order;
}

// Episode index and step of every source row (what the producers put in the batches).
std::vector<std::pair<int64_t, int32_t>> episode_steps(const data::Dataset& d) {
  std::vector<std::pair<int64_t, int32_t>> out;
  const auto episodes = data::segment_episodes(d);
  for (size_t e = 0; e < episodes.size(); ++e)
    for (size_t r = episodes[e].begin; r < episodes[e].end; ++r) out.emplace_back(int64_t(e), int32_t(r - episodes[e].begin));
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The shared library, in process.

TEST(DatasetStream, ShardsPartitionTheEpisodesAndBatchesCarryThem) {
  const data::Dataset& d = sources().hopper_rows;
  const auto episodes = data::segment_episodes(d);
  const auto a = streaming::plan_shard(d, 0, 3), b = streaming::plan_shard(d, 1, 3), c = streaming::plan_shard(d, 2, 3);
  EXPECT_EQ(a.size() + b.size() + c.size(), d.size());
  EXPECT_EQ(a.episodes + b.episodes + c.episodes, episodes.size());
  std::vector<int> seen(d.size(), 0);
  for (const auto* plan : {&a, &b, &c})
    for (size_t p = 0; p < plan->size(); ++p) {
      ++seen[plan->rows[p]];
      EXPECT_EQ(plan->episode_ids[p] % 3, plan->shard);
      EXPECT_EQ(episodes[plan->episode_ids[p]].begin + plan->step_ids[p], plan->rows[p]);
    }
  EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int n) { return n == 1; }));
  EXPECT_THROW(streaming::plan_shard(d, 3, 3), std::invalid_argument);

  msg::TransitionBatch batch;
  streaming::fill_batch(d, b, 10, 100, batch);  // spans several episodes
  ASSERT_EQ(batch.count, 100u);
  data::Dataset back(data::DatasetShape{11, 3, 0, 0});
  streaming::append_batch(batch, back);
  for (size_t i = 0; i < 100; ++i) ASSERT_TRUE(same_row(back, i, d, b.rows[10 + i])) << i;
  EXPECT_THROW(streaming::fill_batch(d, b, b.size() - 5, 10, batch), std::out_of_range);
}

TEST(DatasetStream, DescriptionHasTheWholeDatasetsStatistics) {
  data::Dataset d(data::DatasetShape{2, 1, 0, 0});
  const float obs[4][2] = {{1, 10}, {3, 10}, {5, 10}, {7, 10}};
  const float action[1] = {0};
  for (int i = 0; i < 4; ++i) d.append({obs[i], action, float(i), i == 1, i == 3, obs[i], {}, {}});
  const msg::DatasetDescription desc = streaming::describe_dataset(d, "real", 2);
  EXPECT_EQ(desc.transition_count, 4u);
  EXPECT_EQ(desc.episode_count, 2u);
  EXPECT_EQ(desc.writer_count, 2u);
  EXPECT_FLOAT_EQ(desc.obs_mean[0], 4.0f);
  EXPECT_FLOAT_EQ(desc.obs_std[0], std::sqrt(5.0f));  // population std of 1, 3, 5, 7
  EXPECT_FLOAT_EQ(desc.obs_std[1], 0.0f);
  EXPECT_FLOAT_EQ(desc.reward_mean, 1.5f);
  EXPECT_FLOAT_EQ(desc.reward_std, std::sqrt(1.25f));
  d.metadata["env_name"] = std::string("hopper-medium-v2");
  EXPECT_EQ(streaming::task_from_metadata(d), "hopper");
  d.metadata["task"] = std::string("HalfCheetah-v4");
  EXPECT_EQ(streaming::task_from_metadata(d), "halfcheetah");
}

// ---------------------------------------------------------------------------------------------
// produce -> record, whole processes.

struct RoundTripCase {
  std::vector<std::string> producer_vendors;  // one per shard
  std::string recorder_vendor;
  int domain;
};

void PrintTo(const RoundTripCase& c, std::ostream* os) {
  for (const auto& v : c.producer_vendors) *os << v << " ";
  *os << "-> " << c.recorder_vendor << " (domain " << c.domain << ")";
}

std::string round_trip_name(const ::testing::TestParamInfo<RoundTripCase>& info) {
  std::string name;
  for (const auto& v : info.param.producer_vendors) name += v + "_";
  return name + "to_" + info.param.recorder_vendor;
}

class RoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(RoundTrip, RecordedRowsEqualTheSourceBitForBit) {
  const RoundTripCase c = GetParam();
  const Sources& src = sources();
  const std::string logs = make_log_dir(test_name());
  const std::string out = logs + "/recorded.hdf5";
  const std::string shards = std::to_string(c.producer_vendors.size());
  Process recorder(kRecord,
                   bus_args(c.recorder_vendor, c.domain) +
                       std::vector<std::string>{"--out", out, "--timeout", "60", "--writer-timeout", "30", "--json"},
                   logs, "record");
  ASSERT_TRUE(recorder.wait_for_line("ready", 60s)) << recorder.stderr_text();
  std::vector<std::unique_ptr<Process>> producers;
  for (size_t k = 0; k < c.producer_vendors.size(); ++k)
    producers.push_back(std::make_unique<Process>(
        kProduce,
        bus_args(c.producer_vendors[k], c.domain) +
            std::vector<std::string>{src.hopper, "--shard", std::to_string(k), "--shards", shards, "--batch", "128",
                                     "--wait-readers", "1", "--expect-readers", "1", "--linger", "30", "--json"},
        logs, "produce" + std::to_string(k)));
  const auto rc = recorder.wait(70s);
  ASSERT_TRUE(rc.has_value()) << "recorder hung";
  EXPECT_EQ(*rc, 0) << recorder.stderr_text();
  for (auto& p : producers) {
    const auto prc = p->wait(30s);
    ASSERT_TRUE(prc.has_value()) << p->label() << " hung";
    EXPECT_EQ(*prc, 0) << p->stderr_text();
  }
  const json report = last_json(recorder);
  EXPECT_TRUE(report.value("ok", false));
  EXPECT_EQ(report.value("rows", 0), 3000);
  ASSERT_EQ(report["streams"].size(), 1u);
  EXPECT_EQ(report["streams"][0]["writers"].size(), c.producer_vendors.size());

  const data::Dataset got = data::read_d4rl(out);
  const data::RowProvenance provenance = data::read_row_provenance(out);
  ASSERT_EQ(got.size(), src.hopper_rows.size());
  ASSERT_EQ(provenance.size(), got.size());
  EXPECT_EQ(data::to_string(got.metadata.at("task")), "hopper");
  EXPECT_EQ(data::to_string(got.metadata.at("streams/real/transition_count")), "3000");
  EXPECT_EQ(data::to_string(got.metadata.at("streams/real/writer_count")), shards);
  EXPECT_EQ(data::to_string(got.metadata.at("writers/0/name")), "produce/shard0");
  EXPECT_TRUE(std::all_of(provenance.origin.begin(), provenance.origin.end(), [](int8_t o) { return o == 0; }));

  // The source's last episode is cut off by the end of the file (no flag). Recorded by shards, its
  // rows end where the next shard's begin unless its shard comes last: then it is flagged a timeout.
  const auto steps = episode_steps(src.hopper_rows);
  const int64_t shard_count = int64_t(c.producer_vendors.size());
  data::Dataset want = src.hopper_rows;
  const bool last_unflagged = !want.terminals.back() && !want.timeouts.back();
  const bool cut_expected = last_unflagged && steps.back().first % shard_count != shard_count - 1;
  if (cut_expected) want.timeouts.back() = 1;
  EXPECT_EQ(report.value("episodes_cut", -1), cut_expected ? 1 : 0);
  // D4RL-valid: wherever the episode or the writer changes, the row before is a terminal or a timeout,
  // so D4RL-style segmentation finds the source's episodes and nothing spans two.
  for (size_t i = 1; i < got.size(); ++i) {
    if (provenance.episode_id[i] != provenance.episode_id[i - 1] || provenance.writer[i] != provenance.writer[i - 1]) {
      ASSERT_TRUE(got.terminals[i - 1] || got.timeouts[i - 1]) << "unflagged episode boundary before row " << i;
    }
  }
  const auto ranges = data::segment_episodes(got);
  EXPECT_EQ(ranges.size(), size_t(steps.back().first + 1));
  for (const auto& r : ranges)
    ASSERT_EQ(provenance.episode_id[r.begin], provenance.episode_id[r.end - 1]) << "an episode spans two";
  // In source order (by episode and step) every row is the source's, bit for bit.
  const auto order = source_order(provenance);
  for (size_t i = 0; i < order.size(); ++i) {
    ASSERT_EQ(std::pair(provenance.episode_id[order[i]], provenance.step_id[order[i]]), steps[i]) << "row " << i;
    ASSERT_TRUE(same_row(got, order[i], want, i)) << "source row " << i;
  }
  // The file's own order is (writer, seq): shard 0's episodes first, in file order.
  for (size_t i = 1; i < provenance.size(); ++i) {
    ASSERT_LE(provenance.writer[i - 1], provenance.writer[i]);
    if (provenance.writer[i - 1] == provenance.writer[i]) {
      ASSERT_LT(std::pair(provenance.episode_id[i - 1], provenance.step_id[i - 1]),
                std::pair(provenance.episode_id[i], provenance.step_id[i]));
    }
  }
  for (size_t i = 0; i < provenance.size(); ++i)
    ASSERT_EQ(provenance.episode_id[i] % int64_t(c.producer_vendors.size()), provenance.writer[i]);
}

INSTANTIATE_TEST_SUITE_P(Vendors, RoundTrip,
                         ::testing::Values(RoundTripCase{{"fastdds"}, "cyclone", 101},
                                           RoundTripCase{{"cyclone"}, "fastdds", 102},
                                           RoundTripCase{{"fastdds", "cyclone"}, "fastdds", 103},
                                           RoundTripCase{{"fastdds", "cyclone"}, "cyclone", 104},
                                           // five shards: the source's cut-off last episode (131 of 132) is
                                           // shard 1's, whose rows shard 2's follow: it must be flagged
                                           RoundTripCase{{"fastdds", "cyclone", "fastdds", "cyclone", "fastdds"},
                                                         "cyclone", 113}),
                         round_trip_name);

// Two streams into one file: rows of the streams in the order given, origin and generator kept.
TEST(RecordStreams, RealAndSyntheticStreamsGoToOneFileWithTheirOrigin) {
  const Sources& src = sources();
  const std::string logs = make_log_dir(test_name());
  const std::string out = logs + "/mixed.hdf5";
  Process recorder(kRecord,
                   bus_args("cyclone", 110) + std::vector<std::string>{"--stream", "synthetic", "--stream", "real", "--out",
                                                                       out, "--timeout", "60", "--json"},
                   logs, "record");
  ASSERT_TRUE(recorder.wait_for_line("ready", 60s));
  Process real(kProduce,
               bus_args("fastdds", 110) + std::vector<std::string>{src.hopper, "--wait-readers", "1", "--expect-readers",
                                                                   "1"},
               logs, "produce-real");
  Process synthetic(kProduce,
                    bus_args("cyclone", 110) + std::vector<std::string>{src.hopper, "--stream", "synthetic", "--origin",
                                                                        "synthetic", "--generator-id", "hipode/test-gen",
                                                                        "--name", "augment/0", "--wait-readers", "1",
                                                                        "--expect-readers", "1"},
                    logs, "produce-synthetic");
  EXPECT_EQ(recorder.wait(60s).value_or(-1), 0) << recorder.stderr_text();
  EXPECT_EQ(real.wait(30s).value_or(-1), 0) << real.stderr_text();
  EXPECT_EQ(synthetic.wait(30s).value_or(-1), 0) << synthetic.stderr_text();
  const data::Dataset got = data::read_d4rl(out);
  const data::RowProvenance p = data::read_row_provenance(out);
  ASSERT_EQ(got.size(), 6000u);
  // The source's last episode is cut off by the end of the file: where the first stream's rows end
  // it is flagged a timeout (no reader pairs it with the second stream's first row).
  data::Dataset first_stream = src.hopper_rows;
  ASSERT_FALSE(first_stream.terminals.back() || first_stream.timeouts.back()) << "the test needs a cut-off episode";
  first_stream.timeouts.back() = 1;
  for (size_t i = 0; i < 6000; ++i) {
    ASSERT_EQ(p.origin[i], i < 3000 ? 1 : 0) << i;  // --stream synthetic was given first
    ASSERT_EQ(p.writer[i], i < 3000 ? 0 : 1) << i;
    ASSERT_TRUE(same_row(got, i, i < 3000 ? first_stream : src.hopper_rows, i % 3000)) << i;
  }
  EXPECT_EQ(data::to_string(got.metadata.at("record/episodes_cut")), "1");
  EXPECT_EQ(data::to_string(got.metadata.at("writers/0/origin")), "synthetic");
  EXPECT_EQ(data::to_string(got.metadata.at("writers/0/generator_id")), "hipode/test-gen");
  EXPECT_EQ(data::to_string(got.metadata.at("writers/0/name")), "augment/0");
  EXPECT_EQ(data::to_string(got.metadata.at("writers/1/origin")), "real");
  EXPECT_EQ(data::to_string(got.metadata.at("record/streams")), "synthetic,real");
}

// A stream with a rejected batch (NaN) is complete in count but not clean: exit 1, the file
// holds the accepted rows and the report names the batch.
TEST(RecordStreams, RejectedBatchMakesTheRecordFail) {
  const std::string logs = make_log_dir(test_name());
  const std::string out = logs + "/rejected.hdf5";
  Process recorder(kRecord, bus_args("fastdds", 111) + std::vector<std::string>{"--out", out, "--timeout", "60", "--json"},
                   logs, "record");
  ASSERT_TRUE(recorder.wait_for_line("ready", 60s));
  Process sender(kSendPattern,
                 bus_args("cyclone", 111) + std::vector<std::string>{"--transitions", "2560", "--batch", "256",
                                                                     "--nan-in-batch", "3", "--wait-readers", "1",
                                                                     "--expect-readers", "1", "--linger", "5"},
                 logs, "send-pattern");
  const auto rc = recorder.wait(60s);
  ASSERT_TRUE(rc.has_value()) << "recorder hung";
  EXPECT_EQ(*rc, 1) << recorder.stderr_text();
  sender.wait(30s);
  const json report = last_json(recorder);
  EXPECT_EQ(report.value("rows", 0), 2304);
  EXPECT_EQ(report["streams"][0].value("batches_rejected", 0), 1);
  EXPECT_NE(report["streams"][0]["errors"].dump().find("batch 3 rejected: NaN"), std::string::npos)
      << report["streams"][0]["errors"].dump();
  EXPECT_EQ(data::read_d4rl(out).size(), 2304u);
}

// Two streams of different dims into one file: the second stream's batches (halfcheetah, 17 / 6)
// are not recorded, count as rejected in its report with their seq named, and the record fails.
TEST(RecordStreams, StreamsOfOtherDimsAreRejectedNamingTheBatch) {
  const std::string logs = make_log_dir(test_name());
  const std::string cheetah = logs + "/halfcheetah.hdf5", out = logs + "/mixed-dims.hdf5";
  data::write_d4rl(cheetah, actors::record_random_rows(tasks::Task::make("halfcheetah"), 1000, 3, false));
  Process recorder(kRecord,
                   bus_args("cyclone", 112) + std::vector<std::string>{"--stream", "real", "--stream", "synthetic", "--out",
                                                                       out, "--timeout", "60", "--json"},
                   logs, "record");
  ASSERT_TRUE(recorder.wait_for_line("ready", 60s));
  Process real(kProduce,
               bus_args("fastdds", 112) + std::vector<std::string>{sources().hopper, "--wait-readers", "1",
                                                                   "--expect-readers", "1", "--json"},
               logs, "produce-real");
  Process other(kProduce,
                bus_args("fastdds", 112) + std::vector<std::string>{cheetah, "--stream", "synthetic", "--origin", "synthetic",
                                                                    "--name", "augment/0", "--batch", "250",
                                                                    "--wait-readers", "1", "--expect-readers", "1"},
                logs, "produce-other");
  EXPECT_EQ(recorder.wait(60s).value_or(-1), 1) << recorder.stderr_text();
  real.wait(30s);
  other.wait(30s);
  const json report = last_json(recorder);
  EXPECT_EQ(report.value("rows", 0), 3000);
  EXPECT_EQ(report.value("rows_not_recorded", 0), 1000);
  ASSERT_EQ(report["streams"].size(), 2u);
  EXPECT_EQ(report["streams"][0].value("batches_rejected", -1), 0);
  EXPECT_EQ(report["streams"][1].value("batches_rejected", 0), 4);
  EXPECT_EQ(report["streams"][1].value("batches_accepted", -1), 0);
  EXPECT_EQ(report["streams"][1].value("transitions_rejected", 0), 1000);
  const std::string errors = report["streams"][1]["errors"].dump();
  EXPECT_NE(errors.find("batch 0 rejected: dims obs 17 / action 6, the file's are 11 / 3"), std::string::npos) << errors;
  EXPECT_EQ(data::read_d4rl(out).size(), 3000u);
  // With --json every stdout line of a stage is JSON: its events, then its summary.
  for (const Process* p : {&recorder, &real}) {
    std::istringstream lines(p->stdout_text());
    std::vector<json> parsed;
    for (std::string line; std::getline(lines, line);) {
      parsed.push_back(json::parse(line, nullptr, false));
      EXPECT_FALSE(parsed.back().is_discarded()) << p->label() << " printed a line that is not JSON: " << line;
    }
    ASSERT_GE(parsed.size(), 2u) << p->stdout_text();
    EXPECT_EQ(parsed.front().value("event", ""), p == &real ? "publishing" : "ready");
    EXPECT_FALSE(parsed.back().contains("event")) << "the summary comes last";
  }
}

// A recorder that starts after the producer finished gets the head of the stream by replay;
// with 2 batches kept in memory, those batches are made again from the dataset, bit-exact.
TEST(LateRecorder, GetsOldBatchesMadeAgainFromTheFile) {
  const Sources& src = sources();
  const std::string logs = make_log_dir(test_name());
  const std::string out = logs + "/recorded.hdf5";
  // 750 batches of 4: more than the 512-batch transient-local window.
  Process producer(kProduce,
                   bus_args("cyclone", 109) + std::vector<std::string>{src.hopper, "--batch", "4", "--replay-capacity", "2",
                                                                       "--expect-readers", "1", "--linger", "60", "--json"},
                   logs, "produce");
  ASSERT_TRUE(producer.wait_for_line("published", 30s)) << producer.stderr_text();
  Process recorder(kRecord, bus_args("fastdds", 109) + std::vector<std::string>{"--out", out, "--timeout", "60", "--json"},
                   logs, "record");
  EXPECT_EQ(recorder.wait(70s).value_or(-1), 0) << recorder.stderr_text();
  EXPECT_EQ(producer.wait(30s).value_or(-1), 0) << producer.stderr_text();
  const json produced = last_json(producer);
  EXPECT_GT(produced.value("batches_resent", 0), 0) << "expected the head of the stream to be made again";
  const json report = last_json(recorder);
  EXPECT_GT(report["streams"][0]["writers"][0].value("retransmissions", 0), 0);
  const data::Dataset got = data::read_d4rl(out);
  ASSERT_EQ(got.size(), src.hopper_rows.size());
  for (size_t i = 0; i < got.size(); ++i) ASSERT_TRUE(same_row(got, i, src.hopper_rows, i)) << i;
}

// ---------------------------------------------------------------------------------------------
// Bad files: a clear error naming the file, the key and the row; non-zero exit; no stream.

class BadFile : public ::testing::Test {
 protected:
  // Runs hipode-produce on `file` and returns its stderr after checking it failed quickly.
  std::string produce_fails(const std::string& file, const std::string& logs) {
    fs::create_directories(logs);
    Process produce(kProduce, bus_args("cyclone", 105) + std::vector<std::string>{file, "--wait-readers", "1"}, logs,
                    "produce");
    const auto rc = produce.wait(20s);
    EXPECT_TRUE(rc.has_value()) << "hipode-produce hung on a bad file";
    EXPECT_EQ(rc.value_or(-1), 1) << produce.stderr_text();
    EXPECT_EQ(produce.stdout_text().find("publishing"), std::string::npos) << "a bad file must not start a stream";
    return produce.stderr_text();
  }
};

TEST_F(BadFile, MissingKeyIsNamed) {
  const std::string logs = make_log_dir(test_name());
  const std::string file = logs + "/no-rewards.hdf5";
  fs::copy_file(sources().hopper, file);
  {
    H5::H5File h5(file, H5F_ACC_RDWR);
    h5.unlink("rewards");
  }
  const std::string err = produce_fails(file, logs);
  EXPECT_NE(err.find(file + ": missing key 'rewards'"), std::string::npos) << err;
}

TEST_F(BadFile, AFileWithoutTransitionsIsRefused) {
  const std::string logs = make_log_dir(test_name());
  const std::string file = logs + "/empty.hdf5";
  data::write_d4rl(file, data::Dataset(sources().hopper_rows.shape));
  const std::string err = produce_fails(file, logs);
  EXPECT_NE(err.find(file + ": the file holds no transitions"), std::string::npos) << err;
}

TEST_F(BadFile, NaNIsLocatedToItsRowAndColumn) {
  const std::string logs = make_log_dir(test_name());
  const std::string file = logs + "/nan.hdf5";
  data::Dataset d = sources().hopper_rows;
  d.observations[2345 * 11 + 4] = std::nanf("");
  data::write_d4rl(file, d);
  const std::string err = produce_fails(file, logs);
  EXPECT_NE(err.find("key 'observations' row 2345 column 4 is NaN"), std::string::npos) << err;
  EXPECT_NE(err.find(file), std::string::npos) << err;
}

TEST_F(BadFile, TruncatedFileAndMismatchedLengthsAreRefused) {
  const std::string logs = make_log_dir(test_name());
  const std::string truncated = logs + "/truncated.hdf5";
  fs::copy_file(sources().hopper, truncated);
  fs::resize_file(truncated, fs::file_size(truncated) / 2);
  std::string err = produce_fails(truncated, logs + "/t");
  EXPECT_NE(err.find(truncated + ": "), std::string::npos) << err;

  const std::string short_rewards = logs + "/short-rewards.hdf5";
  fs::copy_file(sources().hopper, short_rewards);
  {
    H5::H5File h5(short_rewards, H5F_ACC_RDWR);
    H5::DataSet rewards = h5.openDataSet("rewards");
    const hsize_t size[1] = {2999};
    rewards.extend(size);
  }
  err = produce_fails(short_rewards, logs + "/s");
  EXPECT_NE(err.find("key 'rewards' has 2999 rows but 'observations' has 3000"), std::string::npos) << err;
}

TEST(ProduceArguments, ShardBeyondTheCountIsAnError) {
  const std::string logs = make_log_dir(test_name());
  Process produce(kProduce, bus_args("cyclone", 105) + std::vector<std::string>{sources().hopper, "--shard", "2", "--shards", "2"},
                  logs, "produce");
  EXPECT_EQ(produce.wait(20s).value_or(-1), 1);
  EXPECT_NE(produce.stderr_text().find("--shard 2 is not below --shards 2"), std::string::npos) << produce.stderr_text();
}

// ---------------------------------------------------------------------------------------------
// A producer that dies or is stopped mid-stream.

namespace {

// Waits (deadline scaled by time_scale()) until the recorder's progress line (every 2 s) counts
// accepted batches: the producer is stopped once the recorder has some of its stream, not after
// a fixed time (which raced delivery on a loaded machine).
bool recorder_has_batches(Process& recorder, std::chrono::milliseconds timeout) {
  const std::regex some("transitions accepted in [1-9]");
  const auto deadline = std::chrono::steady_clock::now() + timeout * time_scale();
  while (std::chrono::steady_clock::now() < deadline && recorder.running()) {
    if (std::regex_search(recorder.stderr_text(), some)) return true;
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

}  // namespace

TEST(KilledProducer, RecorderReportsTheStreamIncompleteAndExits1) {
  const std::string logs = make_log_dir(test_name());
  const std::string out = logs + "/partial.hdf5";
  Process recorder(kRecord,
                   bus_args("cyclone", 106) + std::vector<std::string>{"--out", out, "--timeout", "60",
                                                                       "--writer-timeout", "2", "--json"},
                   logs, "record");
  ASSERT_TRUE(recorder.wait_for_line("ready", 60s));
  Process producer(kProduce,
                   bus_args("fastdds", 106) + std::vector<std::string>{sources().hopper, "--batch", "64", "--rate", "5",
                                                                       "--wait-readers", "1"},
                   logs, "produce");
  hipode::testing::DumpOnFailure dump{&recorder, &producer};
  // 47 batches at 5/s: about 9 s of stream, stopped a moment after the first batches came.
  ASSERT_TRUE(recorder_has_batches(recorder, 30s)) << recorder.stderr_text();
  producer.kill(SIGKILL);
  const auto start = std::chrono::steady_clock::now();
  const auto rc = recorder.wait(30s);
  ASSERT_TRUE(rc.has_value()) << "recorder hung after its writer was killed";
  EXPECT_LT(std::chrono::steady_clock::now() - start, 15s * time_scale());
  EXPECT_EQ(*rc, 1) << recorder.stderr_text();
  const json report = last_json(recorder);
  EXPECT_FALSE(report.value("ok", true));
  ASSERT_EQ(report["streams"].size(), 1u);
  EXPECT_FALSE(report["streams"][0].value("complete", true));
  ASSERT_EQ(report["streams"][0]["writers"].size(), 1u);
  EXPECT_EQ(report["streams"][0]["writers"][0].value("state", ""), "lost");
  // What arrived is written, and it is the head of the source.
  const data::Dataset got = data::read_d4rl(out);
  EXPECT_GT(got.size(), 0u);
  EXPECT_LT(got.size(), 3000u);
  EXPECT_EQ(data::to_string(got.metadata.at("record/complete")), "0");
  for (size_t i = 0; i < got.size(); ++i) ASSERT_TRUE(same_row(got, i, sources().hopper_rows, i)) << i;
}

TEST(InterruptedProducer, StreamEndsAsAbortedWithTheReason) {
  const std::string logs = make_log_dir(test_name());
  const std::string out = logs + "/partial.hdf5";
  Process recorder(kRecord, bus_args("fastdds", 107) + std::vector<std::string>{"--out", out, "--timeout", "60", "--json"},
                   logs, "record");
  ASSERT_TRUE(recorder.wait_for_line("ready", 60s));
  Process producer(kProduce,
                   bus_args("cyclone", 107) + std::vector<std::string>{sources().hopper, "--batch", "64", "--rate", "5",
                                                                       "--wait-readers", "1"},
                   logs, "produce");
  hipode::testing::DumpOnFailure dump{&recorder, &producer};
  ASSERT_TRUE(recorder_has_batches(recorder, 30s)) << recorder.stderr_text();
  producer.kill(SIGTERM);
  EXPECT_EQ(producer.wait(10s).value_or(-1), 4) << producer.stderr_text();
  const auto rc = recorder.wait(20s);
  ASSERT_TRUE(rc.has_value()) << "recorder hung after its writer aborted";
  EXPECT_EQ(*rc, 1);
  const json report = last_json(recorder);
  const json& writer = report["streams"][0]["writers"][0];
  EXPECT_EQ(writer.value("state", ""), "aborted");
  EXPECT_NE(writer.value("end_reason", "").find("interrupted after"), std::string::npos) << writer.dump();
}

// ---------------------------------------------------------------------------------------------
// hipode-collect

namespace {

data::Dataset collect(const std::string& logs, const std::string& label, std::vector<std::string> args) {
  Process p(kCollect, args, logs, label);
  const auto rc = p.wait(60s);
  EXPECT_EQ(rc.value_or(-1), 0) << p.stderr_text();
  const auto out = std::find(args.begin(), args.end(), "--out");
  return data::read_d4rl(*(out + 1));
}

bool same_dataset(const data::Dataset& a, const data::Dataset& b) {
  return a.observations == b.observations && a.actions == b.actions && a.rewards == b.rewards &&
         a.terminals == b.terminals && a.timeouts == b.timeouts && a.next_observations == b.next_observations &&
         a.qpos == b.qpos && a.qvel == b.qvel;
}

}  // namespace

TEST(Collect, WritesTheRequestedRowsDeterministicallyBySeed) {
  const std::string logs = make_log_dir(test_name());
  const auto run = [&](const std::string& label, const std::string& seed) {
    return collect(logs, label, {"--task", "walker2d", "--steps", "2500", "--seed", seed, "--out", logs + "/" + label + ".hdf5"});
  };
  const data::Dataset a = run("a", "4"), b = run("b", "4"), c = run("c", "5");
  ASSERT_EQ(a.size(), 2500u);
  EXPECT_EQ(a.shape, (data::DatasetShape{17, 6, 9, 9}));
  EXPECT_TRUE(same_dataset(a, b)) << "same seed, different data";
  EXPECT_FALSE(same_dataset(a, c)) << "different seeds, same data";
  EXPECT_EQ(data::to_string(a.metadata.at("task")), "walker2d");
  EXPECT_EQ(data::to_string(a.metadata.at("policy")), "random");
  const auto episodes = data::segment_episodes(a);
  EXPECT_GT(episodes.size(), 10u);  // random walkers fall within ~20 steps
  EXPECT_FALSE(episodes.back().complete()) << "the last episode is cut off at --steps";
  for (size_t e = 0; e + 1 < episodes.size(); ++e) EXPECT_TRUE(episodes[e].complete());
}

TEST(Collect, PublishesWhatItWritesAndHipodeRecordGetsIt) {
  const std::string logs = make_log_dir(test_name());
  const std::string file = logs + "/collected.hdf5", out = logs + "/recorded.hdf5";
  Process recorder(kRecord,
                   bus_args("fastdds", 108) + std::vector<std::string>{"--stream", "real", "--out", out, "--timeout", "60",
                                                                       "--json"},
                   logs, "record");
  ASSERT_TRUE(recorder.wait_for_line("ready", 60s));
  Process collector(kCollect,
                    bus_args("cyclone", 108) + std::vector<std::string>{"--task", "halfcheetah", "--steps", "1500",
                                                                        "--seed", "2", "--out", file, "--publish", "real",
                                                                        "--wait-readers", "1", "--expect-readers", "1"},
                    logs, "collect");
  EXPECT_EQ(recorder.wait(60s).value_or(-1), 0) << recorder.stderr_text();
  EXPECT_EQ(collector.wait(30s).value_or(-1), 0) << collector.stderr_text();
  const data::Dataset written = data::read_d4rl(file), got = data::read_d4rl(out);
  ASSERT_EQ(written.size(), 1500u);
  ASSERT_EQ(got.size(), 1500u);
  for (size_t i = 0; i < got.size(); ++i) ASSERT_TRUE(same_row(got, i, written, i)) << i;
  EXPECT_EQ(data::to_string(got.metadata.at("streams/real/task")), "halfcheetah");
  EXPECT_EQ(data::to_string(got.metadata.at("writers/0/name")), "collect/halfcheetah");
}

TEST(Collect, ActorCheckpointPolicyActsAsTheActor) {
  const std::string logs = make_log_dir(test_name());
  const std::string checkpoint = logs + "/td3bc.ckpt";
  nn::Td3BcConfig config;
  config.actor_hidden = {32, 32};
  config.critic_hidden = {32, 32};
  config.seed = 3;
  nn::StateNormalizer normalizer = nn::StateNormalizer::identity(11);
  normalizer.mean.setConstant(0.1f);
  normalizer.std.setConstant(2.0f);
  nn::Td3Bc learner(config, 11, 3, normalizer);
  learner.save(checkpoint);
  const std::vector<std::string> args{"--task", "hopper", "--steps", "400", "--seed", "1", "--policy",
                                      "actor:" + checkpoint, "--actor-hidden", "32,32"};
  const data::Dataset a = collect(logs, "a", args + std::vector<std::string>{"--out", logs + "/a.hdf5"});
  const data::Dataset b = collect(logs, "b", args + std::vector<std::string>{"--out", logs + "/b.hdf5"});
  ASSERT_EQ(a.size(), 400u);
  EXPECT_TRUE(same_dataset(a, b));
  nn::Matrix obs(11, 1), action;
  for (size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 11; ++k) obs(k, 0) = a.observation(i)[k];
    learner.act(obs, action);
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(a.action(i)[k], action(k, 0), 1e-5f) << "row " << i;
  }

  Process wrong(kCollect, {"--task", "hopper", "--steps", "10", "--policy", "actor:" + checkpoint, "--out",
                           logs + "/wrong.hdf5"},  // default --actor-hidden 256,256 does not fit
                logs, "wrong-hidden");
  EXPECT_EQ(wrong.wait(30s).value_or(-1), 1);
  EXPECT_NE(wrong.stderr_text().find("--actor-hidden"), std::string::npos) << wrong.stderr_text();
  Process unknown(kCollect, {"--policy", "greedy", "--out", logs + "/x.hdf5"}, logs, "unknown-policy");
  EXPECT_EQ(unknown.wait(30s).value_or(-1), 1);
  EXPECT_NE(unknown.stderr_text().find("unknown --policy 'greedy'"), std::string::npos) << unknown.stderr_text();
}

// --segment: one run collects several policies one after the other (how the medium-replay-like
// datasets of deploy/datasets/ are made); episodes never span two segments.
TEST(Collect, SegmentsHaveTheirStepsNoiseAndSeedsAndEpisodesNeverSpanThem) {
  const std::string logs = make_log_dir(test_name());
  const std::string actor = std::string(HIPODE_SOURCE_DIR) + "/deploy/behaviour/hopper/actor-s00120000.ckpt";
  const auto run = [&](const std::string& label, const std::string& seed, const std::string& second) {
    return collect(logs, label,
                   {"--task", "hopper", "--seed", seed, "--segment", "policy=random,steps=700,name=first", "--segment",
                    "policy=actor:" + actor + ",steps=800" + second, "--no-infos", "--out", logs + "/" + label + ".hdf5"});
  };
  const data::Dataset noisy = run("noisy", "3", ",noise=0.3,sample=1");
  const data::Dataset again = run("again", "3", ",noise=0.3,sample=1");
  const data::Dataset other_seed = run("other-seed", "4", ",noise=0.3,sample=1");
  const data::Dataset plain = run("plain", "3", "");
  ASSERT_EQ(noisy.size(), 1500u);
  ASSERT_EQ(plain.size(), 1500u);
  EXPECT_TRUE(same_dataset(noisy, again)) << "same seed, different data";
  EXPECT_FALSE(same_dataset(noisy, other_seed)) << "different seeds, same data";

  // The segments' rows and metadata.
  EXPECT_EQ(data::to_string(noisy.metadata.at("policy")), "segments");
  EXPECT_EQ(std::get<int64_t>(noisy.metadata.at("segment_count")), 2);
  EXPECT_EQ(std::get<int64_t>(noisy.metadata.at("segments/0/first_row")), 0);
  EXPECT_EQ(std::get<int64_t>(noisy.metadata.at("segments/0/steps")), 700);
  EXPECT_EQ(data::to_string(noisy.metadata.at("segments/0/name")), "first");
  EXPECT_EQ(data::to_string(noisy.metadata.at("segments/0/policy")), "random");
  EXPECT_EQ(std::get<int64_t>(noisy.metadata.at("segments/1/first_row")), 700);
  EXPECT_EQ(std::get<int64_t>(noisy.metadata.at("segments/1/steps")), 800);
  EXPECT_EQ(std::get<double>(noisy.metadata.at("segments/1/noise")), 0.3);
  EXPECT_EQ(std::get<int64_t>(noisy.metadata.at("segments/1/sample")), 1);

  // Episodes never span the boundary: the episode running at row 699 ends there (a time-out if
  // it was cut off), and one starts at row 700; the last one is cut off at the end (no flag).
  for (const data::Dataset* d : {&noisy, &plain}) {
    EXPECT_TRUE(d->terminals[699] || d->timeouts[699]);
    bool starts_at_700 = false;
    for (const auto& e : data::segment_episodes(*d)) {
      EXPECT_FALSE(e.begin < 700 && e.end > 700) << "episode [" << e.begin << ", " << e.end << ") spans the segments";
      starts_at_700 |= e.begin == 700;
    }
    EXPECT_TRUE(starts_at_700);
    EXPECT_FALSE(d->terminals.back() || d->timeouts.back());
  }

  // Same random segment in both; the actor segment starts from the same state, and noise changes
  // its actions (kept in the control range).
  for (size_t i = 0; i < 700; ++i) ASSERT_TRUE(same_row(noisy, i, plain, i)) << i;
  EXPECT_TRUE(same_bits(noisy.observations, 700, plain.observations, 700, 11));
  size_t differing = 0;
  for (size_t i = 700; i < 1500; ++i)
    for (int k = 0; k < 3; ++k) ASSERT_LE(std::abs(noisy.action(i)[k]), 1.0f) << "row " << i;
  for (int k = 0; k < 3; ++k) differing += noisy.action(700)[k] != plain.action(700)[k];
  EXPECT_EQ(differing, 3u) << "noise=0.3 did not change the actor's first action";

  Process bad(kCollect, {"--segment", "policy=random", "--out", logs + "/bad.hdf5"}, logs, "no-steps");
  EXPECT_EQ(bad.wait(30s).value_or(-1), 1);
  EXPECT_NE(bad.stderr_text().find("steps=N is required"), std::string::npos) << bad.stderr_text();
  Process both(kCollect, {"--policy", "random", "--segment", "policy=random,steps=5", "--out", logs + "/both.hdf5"},
               logs, "both");
  EXPECT_NE(both.wait(30s).value_or(-1), 0);
}
