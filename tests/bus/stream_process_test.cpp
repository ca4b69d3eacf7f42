// Whole-process stream tests: hipode-send-pattern and hipode-verify-stream
// run as separate processes on Fast DDS or Cyclone DDS over loopback sockets.
// Each test uses its own DDS domain so tests can run side by side.
#include <gtest/gtest.h>
#include <signal.h>

#include <nlohmann/json.hpp>
#include <thread>

#include "support/process.hpp"

using hipode::testing::make_log_dir;
using hipode::testing::Process;
using nlohmann::json;
using namespace std::chrono_literals;

namespace {

const std::string kSend = std::string(HIPODE_BIN_DIR) + "/hipode-send-pattern";
const std::string kVerify = std::string(HIPODE_BIN_DIR) + "/hipode-verify-stream";

std::vector<std::string> bus_args(const std::string& vendor, int domain) {
  return {"--dds", vendor, "--domain", std::to_string(domain), "--network", "loopback"};
}

std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

json report_of(const Process& p) {
  const std::string line = p.last_stdout_line();
  try {
    return json::parse(line);
  } catch (const std::exception&) {
    ADD_FAILURE() << p.label() << " printed no JSON report; stderr:\n" << p.stderr_text();
    return json::object();
  }
}

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name)
    if (c == '/') c = '_';
  return name;
}

struct Pair {
  std::string writer, reader;
  int domain;
};

// For ctest's listing ("GetParam() = ..."), which otherwise shows the struct's bytes.
void PrintTo(const Pair& p, std::ostream* os) { *os << p.writer << " -> " << p.reader << " (domain " << p.domain << ")"; }

std::string pair_name(const ::testing::TestParamInfo<Pair>& info) {
  return info.param.writer + "_to_" + info.param.reader;
}

const auto kPairs = ::testing::Values(Pair{"fastdds", "fastdds", 20}, Pair{"cyclone", "cyclone", 21},
                                      Pair{"fastdds", "cyclone", 22}, Pair{"cyclone", "fastdds", 23});

}  // namespace

// 500 000 transitions, bit-exact, complete accounting, three runs per pair
// (the silent loss of docs/bus.md showed in one run of three).
class Interop : public ::testing::TestWithParam<Pair> {};

TEST_P(Interop, HalfAMillionTransitionsBitExactThreeTimes) {
  const Pair p = GetParam();
  for (int run = 0; run < 3; ++run) {
    SCOPED_TRACE("run " + std::to_string(run));
    const std::string logs = make_log_dir(test_name() + "-run" + std::to_string(run));
    Process reader(kVerify,
                   bus_args(p.reader, p.domain) + std::vector<std::string>{"--pattern-seed", "7", "--obs-dim", "11",
                                                                           "--action-dim", "3", "--timeout", "120",
                                                                           "--json", "--name", "verify"},
                   logs, "reader");
    ASSERT_TRUE(reader.wait_for_line("ready", 60s));
    Process writer(kSend,
                   bus_args(p.writer, p.domain) + std::vector<std::string>{"--seed", "7", "--transitions", "500000",
                                                                           "--batch", "256", "--wait-readers", "1",
                                                                           "--expect-readers", "1", "--linger", "60",
                                                                           "--json"},
                   logs, "writer");
    hipode::testing::DumpOnFailure dump{&reader, &writer};
    const auto reader_rc = reader.wait(150s);
    ASSERT_TRUE(reader_rc.has_value()) << "reader hung";
    const auto writer_rc = writer.wait(60s);
    ASSERT_TRUE(writer_rc.has_value()) << "writer hung";
    const json r = report_of(reader);
    EXPECT_EQ(*reader_rc, 0) << reader.stderr_text();
    EXPECT_EQ(*writer_rc, 0) << writer.stderr_text();
    EXPECT_EQ(r.value("transitions_accepted", 0), 500000);
    EXPECT_EQ(r.value("pattern_errors", -1), 0);
    EXPECT_TRUE(r.value("complete", false));
    ASSERT_EQ(r["writers"].size(), 1u);
    EXPECT_TRUE(r["writers"][0].value("digest_ok", false));
    EXPECT_EQ(r["writers"][0].value("expected_batches", 0), 1954);
    std::cout << p.writer << " -> " << p.reader << " run " << run << ": "
              << r.value("transitions_per_s", 0.0) << " transitions/s, batches repaired "
              << r["writers"][0].value("retransmissions", 0) << ", replay requests "
              << r["writers"][0].value("replay_requests", 0) << std::endl;
  }
}
INSTANTIATE_TEST_SUITE_P(Pairs, Interop, kPairs, pair_name);

// A reader that starts after the writer has published everything still gets
// the whole stream: the transient-local window plus replay for the rest.
class LateJoiner : public ::testing::TestWithParam<Pair> {};

TEST_P(LateJoiner, GetsTheWholeStream) {
  const Pair p = GetParam();
  const int domain = p.domain + 10;
  const std::string logs = make_log_dir(test_name());
  Process writer(kSend,
                 bus_args(p.writer, domain) + std::vector<std::string>{"--seed", "9", "--transitions", "200000",
                                                                       "--batch", "128", "--expect-readers", "1",
                                                                       "--linger", "90", "--json"},
                 logs, "writer");
  ASSERT_TRUE(writer.wait_for_line("published", 60s)) << writer.stderr_text();
  std::this_thread::sleep_for(500ms);
  Process reader(kVerify,
                 bus_args(p.reader, domain) + std::vector<std::string>{"--pattern-seed", "9", "--timeout", "90",
                                                                       "--json"},
                 logs, "reader");
  hipode::testing::DumpOnFailure dump{&reader, &writer};
  const auto reader_rc = reader.wait(100s);
  ASSERT_TRUE(reader_rc.has_value()) << "reader hung";
  const json r = report_of(reader);
  EXPECT_EQ(*reader_rc, 0) << reader.stderr_text();
  EXPECT_EQ(r.value("transitions_accepted", 0), 200000);
  EXPECT_EQ(r.value("pattern_errors", -1), 0);
  EXPECT_GT(r["writers"][0].value("retransmissions", 0), 0) << "expected the head of the stream to come by replay";
  const auto writer_rc = writer.wait(30s);
  ASSERT_TRUE(writer_rc.has_value());
  EXPECT_EQ(*writer_rc, 0) << "writer did not hear that the reader completed:\n" << writer.stderr_text();
}
INSTANTIATE_TEST_SUITE_P(Pairs, LateJoiner, kPairs, pair_name);

// Batches dropped on their first send (the silent loss, made deterministic)
// are found by the reader and repaired; the consumer sees every batch once.
class SilentLoss : public ::testing::TestWithParam<Pair> {};

TEST_P(SilentLoss, IsDetectedAndRepaired) {
  const Pair p = GetParam();
  const int domain = p.domain + 20;
  const std::string logs = make_log_dir(test_name());
  Process reader(kVerify, bus_args(p.reader, domain) + std::vector<std::string>{"--pattern-seed", "5", "--json"}, logs,
                 "reader");
  ASSERT_TRUE(reader.wait_for_line("ready", 60s));
  Process writer(kSend,
                 bus_args(p.writer, domain) + std::vector<std::string>{"--seed", "5", "--transitions", "64000",
                                                                       "--batch", "64", "--wait-readers", "1",
                                                                       "--drop-batch", "0", "--drop-batch", "300",
                                                                       "--drop-batch", "301", "--drop-batch", "302",
                                                                       "--drop-batch", "999", "--expect-readers", "1",
                                                                       "--json"},
                 logs, "writer");
  hipode::testing::DumpOnFailure dump{&reader, &writer};
  const auto reader_rc = reader.wait(60s);
  ASSERT_TRUE(reader_rc.has_value()) << "reader hung";
  const json r = report_of(reader);
  EXPECT_EQ(*reader_rc, 0) << reader.stderr_text();
  EXPECT_EQ(r.value("transitions_accepted", 0), 64000);
  EXPECT_EQ(r["writers"][0].value("batches_received", 0), 1000) << "each batch counted once";
  EXPECT_GE(r["writers"][0].value("retransmissions", 0), 5);
  EXPECT_EQ(r.value("pattern_errors", -1), 0);
  EXPECT_EQ(writer.wait(30s).value_or(-1), 0) << writer.stderr_text();
}
INSTANTIATE_TEST_SUITE_P(Pairs, SilentLoss, kPairs, pair_name);

// A reader expecting obs dimension 11 that receives 17 says so clearly and
// keeps running: a second, well-formed writer of the same stream gets through.
TEST(BadInput, WrongDimensionsAreRejectedAndTheReaderKeepsRunning) {
  const int domain = 60;
  const std::string logs = make_log_dir(test_name());
  Process reader(kVerify,
                 bus_args("cyclone", domain) + std::vector<std::string>{"--obs-dim", "11", "--action-dim", "3",
                                                                        "--writers", "2", "--json"},
                 logs, "reader");
  ASSERT_TRUE(reader.wait_for_line("ready", 60s));
  Process bad(kSend,
              bus_args("fastdds", domain) + std::vector<std::string>{"--name", "wrong-dims", "--obs-dim", "17",
                                                                     "--action-dim", "6", "--transitions", "5000",
                                                                     "--wait-readers", "1", "--expect-readers", "1"},
              logs, "bad-writer");
  ASSERT_TRUE(bad.wait_for_line("published", 30s));
  Process good(kSend,
               bus_args("cyclone", domain) + std::vector<std::string>{"--name", "right-dims", "--transitions", "5000",
                                                                      "--wait-readers", "1", "--expect-readers", "1"},
               logs, "good-writer");
  hipode::testing::DumpOnFailure dump{&reader, &bad, &good};
  const auto rc = reader.wait(60s);
  ASSERT_TRUE(rc.has_value()) << "reader hung";
  EXPECT_EQ(*rc, 1) << "rejections must make the check fail";
  const json r = report_of(reader);
  EXPECT_EQ(r.value("transitions_accepted", 0), 5000);
  EXPECT_EQ(r.value("transitions_rejected", 0), 5000);
  const std::string errors = r["errors"].dump();
  EXPECT_NE(errors.find("writer 'wrong-dims'"), std::string::npos) << errors;
  EXPECT_NE(errors.find("obs_dim 17, expected 11"), std::string::npos) << errors;
  EXPECT_NE(reader.stderr_text().find("obs_dim 17, expected 11"), std::string::npos);
  for (const auto& w : r["writers"]) {
    if (w["writer_name"] == "right-dims") {
      EXPECT_EQ(w.value("batches_accepted", 0), 20);
      EXPECT_EQ(w.value("batches_rejected", -1), 0);
    } else {
      EXPECT_EQ(w.value("batches_accepted", -1), 0);
      EXPECT_EQ(w.value("batches_rejected", 0), 20);
    }
  }
}

TEST(BadInput, NaNAndInfBatchesAreRejectedCountedAndReported) {
  const int domain = 61;
  const std::string logs = make_log_dir(test_name());
  Process reader(kVerify,
                 bus_args("fastdds", domain) + std::vector<std::string>{"--pattern-seed", "3", "--obs-dim", "11",
                                                                        "--action-dim", "3", "--json"},
                 logs, "reader");
  ASSERT_TRUE(reader.wait_for_line("ready", 60s));
  Process writer(kSend,
                 bus_args("cyclone", domain) + std::vector<std::string>{"--seed", "3", "--transitions", "25600",
                                                                        "--batch", "256", "--nan-in-batch", "5",
                                                                        "--inf-in-batch", "9", "--wait-readers", "1",
                                                                        "--expect-readers", "1"},
                 logs, "writer");
  hipode::testing::DumpOnFailure dump{&reader, &writer};
  const auto rc = reader.wait(60s);
  ASSERT_TRUE(rc.has_value()) << "reader hung";
  EXPECT_EQ(*rc, 1);
  const json r = report_of(reader);
  EXPECT_TRUE(r.value("complete", false)) << "delivery itself was complete";
  EXPECT_EQ(r.value("batches_rejected", 0), 2);
  EXPECT_EQ(r.value("batches_accepted", 0), 98);
  EXPECT_EQ(r.value("pattern_errors", -1), 0);
  const std::string errors = r["errors"].dump();
  EXPECT_NE(errors.find("batch 5 rejected: NaN in 'obs' at transition 128, component 0"), std::string::npos) << errors;
  EXPECT_NE(errors.find("batch 9 rejected: Inf in 'rewards' at transition 255"), std::string::npos) << errors;
}

// A writer killed mid-stream leaves the reader reporting an incomplete
// stream within its writer timeout, not hanging.
class KilledWriter : public ::testing::TestWithParam<Pair> {};

TEST_P(KilledWriter, LeavesAnIncompleteReportNotAHang) {
  const Pair p = GetParam();
  const int domain = p.domain + 50;
  const std::string logs = make_log_dir(test_name());
  Process reader(kVerify,
                 bus_args(p.reader, domain) + std::vector<std::string>{"--writer-timeout", "2", "--timeout", "60",
                                                                       "--json"},
                 logs, "reader");
  ASSERT_TRUE(reader.wait_for_line("ready", 60s));
  Process writer(kSend,
                 bus_args(p.writer, domain) + std::vector<std::string>{"--transitions", "100000", "--batch", "100",
                                                                       "--pause-after", "300", "--wait-readers", "1"},
                 logs, "writer");
  hipode::testing::DumpOnFailure dump{&reader, &writer};
  // "paused" comes once the reader acknowledged the 300 batches (a fixed 300 ms wait here raced
  // their delivery under load: "lost after 204 batches").
  ASSERT_TRUE(writer.wait_for_line("paused", 30s)) << writer.stderr_text();
  writer.kill(SIGKILL);
  const auto start = std::chrono::steady_clock::now();
  const auto rc = reader.wait(30s);
  ASSERT_TRUE(rc.has_value()) << "reader hung after the writer died";
  EXPECT_LT(std::chrono::steady_clock::now() - start, 15s * hipode::testing::time_scale());
  EXPECT_EQ(*rc, 1);
  const json r = report_of(reader);
  EXPECT_FALSE(r.value("complete", true));
  EXPECT_TRUE(r.value("done", false));
  ASSERT_EQ(r["writers"].size(), 1u);
  EXPECT_EQ(r["writers"][0]["state"], "lost");
  EXPECT_EQ(r["writers"][0].value("batches_received", 0), 300);
  EXPECT_EQ(r["writers"][0]["missing"], json::array()) << "the writer's heartbeat said 300 were published";
  EXPECT_NE(reader.stderr_text().find("lost after 300 batches; stream incomplete"), std::string::npos)
      << reader.stderr_text();
}
INSTANTIATE_TEST_SUITE_P(Pairs, KilledWriter, kPairs, pair_name);
