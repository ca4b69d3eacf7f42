// DDS Security on each vendor (deploy/make-security.sh, --security; docs/security.md), with whole
// processes: a secured pipeline runs and reconciles while a participant without a certificate
// listens and injects on the same domain; a participant of another CA sees nothing; an identity
// without permission for a topic is refused; tampered permissions and an expired certificate are
// refused, by hipode's own check and by the vendor alone; a secured pipeline that mixes vendors is
// refused at start. DDS domains 220..229 (secured domains stop at 230: Cyclone reads no higher id).
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "bus/bus.hpp"
#include "bus/status.hpp"
#include "support/process.hpp"

using hipode::testing::make_log_dir;
using hipode::testing::Process;
using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
namespace bus = hipode::bus;
namespace msg = hipode::msg;

namespace {

const std::string kBin = HIPODE_BIN_DIR;
const std::string kMakeSecurity = std::string(HIPODE_SOURCE_DIR) + "/deploy/make-security.sh";
const std::string kTiny = std::string(HIPODE_SOURCE_DIR) + "/tests/pipeline/pipelines/tiny.yaml";
const std::vector<std::string> kTinyStages{"augment/shard0", "augment/shard1",     "learn/td3bc-real",
                                           "learn/td3bc-hipode", "learn/late", "produce"};

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name)
    if (c == '/') c = '_';
  return name;
}

std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<std::string> bus_args(const std::string& vendor, int domain) {
  return {"--dds", vendor, "--domain", std::to_string(domain), "--network", "loopback"};
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The JSON object of the last stdout line that holds one ({} if none).
json last_json(const hipode::runtime::ChildProcess& p) {
  std::istringstream lines(p.stdout_text());
  json last = json::object();
  for (std::string line; std::getline(lines, line);) {
    if (line.empty() || line[0] != '{') continue;
    try {
      last = json::parse(line);
    } catch (const std::exception&) {
    }
  }
  return last;
}

// deploy/make-security.sh DIR ARGS...
void make_security(const std::string& logs, const std::string& dir, const std::vector<std::string>& args,
                   const std::string& label = "make-security") {
  Process make(kMakeSecurity, std::vector<std::string>{dir} + args, logs, label);
  ASSERT_EQ(make.wait(60s).value_or(-1), 0) << make.stderr_text();
}

// A secured hipode-send-pattern (identity produce) and hipode-verify-stream (identity `reader`
// under `reader_dir`), both bounded by timeout_s: what the reader got. The sender exits 0 if the
// reader got the whole stream, else 3.
json secured_transfer(const std::string& logs, const std::string& vendor, int domain, const std::string& producer_dir,
                      const std::string& reader_dir, const std::string& reader, double timeout_s, int sender_exit) {
  Process verify(kBin + "/hipode-verify-stream",
                 bus_args(vendor, domain) + std::vector<std::string>{"--security", reader_dir, "--identity", reader,
                                                                     "--pattern-seed", "4", "--timeout",
                                                                     std::to_string(timeout_s), "--json"},
                 logs, "verify");
  Process send(kBin + "/hipode-send-pattern",
               bus_args(vendor, domain) + std::vector<std::string>{"--security", producer_dir, "--identity", "produce",
                                                                   "--transitions", "4000", "--seed", "4",
                                                                   "--wait-readers", "1", "--wait-readers-timeout",
                                                                   std::to_string(timeout_s), "--expect-readers", "1",
                                                                   "--linger", std::to_string(timeout_s)},
               logs, "send");
  hipode::testing::DumpOnFailure dump{&verify, &send};
  EXPECT_EQ(send.wait(std::chrono::seconds(int(timeout_s) + 30)).value_or(-1), sender_exit);
  const auto code = verify.wait(std::chrono::seconds(int(timeout_s) + 30));
  EXPECT_TRUE(code.has_value());
  return last_json(verify);
}

uint64_t result_count(const json& stage, const char* key) {
  const json& r = stage.at("result");
  return r.is_object() && r.contains(key) ? r.at(key).get<uint64_t>() : ~0ull;
}

const json& stage_of(const json& summary, const std::string& name) {
  static const json none = json{{"result", nullptr}};
  for (const json& s : summary.at("stages"))
    if (s.at("name") == name) return s;
  ADD_FAILURE() << "no stage " << name << " in the summary";
  return none;
}

class Security : public ::testing::TestWithParam<std::string> {
 protected:
  const std::string& vendor() const { return GetParam(); }
  // Two domains per vendor and test: base + 0 (fastdds) or base + 1 (cyclone).
  int domain(int base) const { return base + (vendor() == "cyclone" ? 1 : 0); }
};

}  // namespace

// The whole test pipeline (tests/pipeline/pipelines/tiny.yaml) secured on one vendor, hipode-launch
// making every stage's identity; on the same domain an unsecured participant reads every data
// topic and an unsecured writer publishes on both streams the whole time. The learners end with
// exactly the producer's and the augmenters' transitions, from their writers only, and the
// uncertified reader matched no secured writer and received nothing of theirs.
TEST_P(Security, APipelineReconcilesWhileAnUncertifiedParticipantListensAndInjects) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  const int domain_id = domain(220);

  bus::BusConfig config = bus::BusConfig::from_environment();
  config.vendor = *bus::parse_vendor(vendor());
  config.domain_id = uint32_t(domain_id);
  config.participant_name = "intruder";
  auto intruder = bus::make_participant(config);
  auto real = intruder->reader<msg::TransitionBatch>("hipode/real/transitions", "stream_data");
  auto synthetic = intruder->reader<msg::TransitionBatch>("hipode/synthetic/transitions", "stream_data");
  auto descriptions = intruder->reader<msg::DatasetDescription>("hipode/real/description", "stream_control");
  auto statuses = intruder->reader<msg::ComponentStatus>(bus::kStatusTopic, "status");
  auto reports = intruder->reader<msg::LearnerReport>(bus::kLearnerReportTopic, "status");  // only learners write it
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> secured_batches{0}, secured_other{0}, max_matched{0};
  std::thread listen([&] {
    std::vector<msg::TransitionBatch> batches;
    std::vector<msg::DatasetDescription> ds;
    std::vector<msg::ComponentStatus> ss;
    std::vector<msg::LearnerReport> rs;
    while (!stop) {
      real.wait(50ms);
      batches.clear();
      real.take(batches);
      synthetic.take(batches);
      for (const auto& b : batches)
        if (b.writer_name.rfind("intruder", 0) != 0) ++secured_batches;
      ds.clear();
      ss.clear();
      descriptions.take(ds);
      statuses.take(ss);
      rs.clear();
      reports.take(rs);
      secured_other += rs.size();
      for (const auto& d : ds)
        if (d.transition_count == 3000) ++secured_other;  // the pipeline's dataset (the injectors' are 100000000)
      for (const auto& st : ss)
        if (st.component_name.rfind("intruder", 0) != 0) ++secured_other;
      max_matched = std::max<uint64_t>(max_matched.load(), reports.matched_writers());
    }
  });

  std::vector<std::unique_ptr<Process>> injectors;
  for (const char* stream : {"real", "synthetic"})
    injectors.push_back(std::make_unique<Process>(
        kBin + "/hipode-send-pattern",
        bus_args(vendor(), domain_id) + std::vector<std::string>{"--stream", stream, "--name",
                                                                 std::string("intruder-") + stream, "--transitions",
                                                                 "100000000", "--rate", "40", "--linger", "0"},
        logs, std::string("inject-") + stream));

  std::vector<std::string> args{kTiny, "--run-dir", run, "--set", "domain=" + std::to_string(domain_id), "--set",
                                "status_vendor=" + vendor(), "--set", "security.dir=" + run + "/security",
                                "--set", "security.make=[" + kMakeSecurity + "]"};
  for (const std::string& s : kTinyStages) args = args + std::vector<std::string>{"--set", "stages." + s + ".vendor=" + vendor()};
  Process launcher(kBin + "/hipode-launch", args, logs, "launch");
  hipode::testing::DumpOnFailure dump{&launcher};
  const auto code = launcher.wait(150s);
  stop = true;
  listen.join();
  ASSERT_EQ(code.value_or(-1), 0);

  // The injectors were publishing the whole time (still running at the end).
  for (auto& injector : injectors) EXPECT_FALSE(injector->poll().has_value()) << injector->stderr_text();

  const json summary = json::parse(read_text(run + "/summary.json"));
  EXPECT_EQ(summary.at("result"), "ok");
  const json &produce = stage_of(summary, "produce"), &a0 = stage_of(summary, "augment/shard0"),
             &a1 = stage_of(summary, "augment/shard1");
  EXPECT_EQ(result_count(produce, "transitions"), 3000u);
  EXPECT_EQ(produce.at("result").at("complete_readers"), 5);
  EXPECT_EQ(result_count(a0, "real_received"), 3000u);
  EXPECT_EQ(result_count(a1, "real_received"), 3000u);
  const uint64_t synthetic_published = result_count(a0, "synthetic_published") + result_count(a1, "synthetic_published");
  EXPECT_GT(synthetic_published, 0u);
  for (const char* name : {"learn/td3bc-real", "learn/td3bc-hipode", "learn/late"}) {
    const json& l = stage_of(summary, name);
    EXPECT_EQ(result_count(l, "real_received"), 3000u) << name;
    EXPECT_EQ(l.at("result").at("complete"), true) << name;
    // Only the pipeline's writers: one producer shard, and the two augmenter shards.
    for (const json& stream : l.at("result").at("streams")) {
      for (const json& w : stream.at("writers"))
        EXPECT_EQ(w.at("writer_name").get<std::string>().rfind("intruder", 0), std::string::npos) << name << ": " << w.dump();
      EXPECT_EQ(stream.value("foreign", 0), 0) << name;
    }
  }
  EXPECT_EQ(result_count(stage_of(summary, "learn/td3bc-hipode"), "synthetic_received"), synthetic_published);
  EXPECT_EQ(result_count(stage_of(summary, "learn/late"), "synthetic_received"), synthetic_published);

  EXPECT_EQ(secured_batches.load(), 0u) << "the uncertified reader received the pipeline's batches";
  EXPECT_EQ(secured_other.load(), 0u) << "the uncertified reader received the pipeline's descriptions, status or reports";
  EXPECT_EQ(max_matched.load(), 0u) << "the uncertified reader matched a learner's report writer";

  // Every stage ran with its own identity, made by the launcher.
  const std::string resolved = read_text(run + "/pipeline.resolved.yaml");
  for (const std::string& s : kTinyStages) {
    std::string id = s;
    for (char& c : id)
      if (c == '/') c = '.';
    EXPECT_TRUE(fs::exists(run + "/security/identities/" + id + "/permissions.p7s")) << id;
    EXPECT_NE(resolved.find(id), std::string::npos) << id;
  }
  EXPECT_TRUE(fs::exists(run + "/security/identities/hipode-launch/cert.pem"));
  EXPECT_NE(resolved.find("--security"), std::string::npos);
}

// A participant whose certificate comes from another CA is not authenticated: it gets nothing.
TEST_P(Security, AParticipantOfAnotherCaReceivesNothing) {
  const std::string logs = make_log_dir(test_name());
  make_security(logs, logs + "/ours", {"produce=producer", "learn=consumer"}, "make-ours");
  make_security(logs, logs + "/theirs", {"learn=consumer"}, "make-theirs");
  // Control: the same reader identity of our CA gets the whole stream.
  const json ours = secured_transfer(logs + "/ours", vendor(), domain(222), logs + "/ours", logs + "/ours", "learn", 20, 0);
  EXPECT_EQ(ours.value("ok", false), true) << ours.dump();
  EXPECT_EQ(ours.value("transitions_accepted", 0), 4000);
  const json theirs =
      secured_transfer(logs + "/theirs", vendor(), domain(222), logs + "/ours", logs + "/theirs", "learn", 6, 3);
  EXPECT_EQ(theirs.value("transitions_accepted", -1), 0) << theirs.dump();
  EXPECT_EQ(theirs.value("ok", true), false);
}

// An identity whose permissions do not grant a topic cannot publish or subscribe it: the
// executable says which identity, which topic and where the grants are, and exits 2.
TEST_P(Security, AnIdentityWithoutPermissionForATopicIsRefused) {
  const std::string logs = make_log_dir(test_name()), dir = logs + "/security";
  make_security(logs, dir, {"learn=consumer", "hipode-launch=launcher"});
  make_security(logs, dir, {"--not-permitted-for", "hipode/real*/end", "partial=consumer"}, "make-partial");
  struct Case {
    std::string exe, identity, topic, action;
  };
  const std::vector<Case> cases{{"hipode-send-pattern", "learn", "hipode/real/transitions", "publish"},
                                {"hipode-verify-stream", "hipode-launch", "hipode/real/transitions", "subscribe"},
                                {"hipode-verify-stream", "partial", "hipode/real/end", "subscribe"}};
  for (const Case& c : cases) {
    const std::vector<std::string> bounded =
        c.exe == "hipode-send-pattern" ? std::vector<std::string>{"--linger", "1"} : std::vector<std::string>{"--timeout", "5"};
    Process p(kBin + "/" + c.exe,
              bus_args(vendor(), domain(224)) + std::vector<std::string>{"--security", dir, "--identity", c.identity} +
                  bounded,
              logs, c.exe + "-" + c.identity);
    const auto code = p.wait(30s);
    EXPECT_EQ(code.value_or(-1), 2) << c.exe << " as " << c.identity << ":\n" << p.stderr_text();
    const std::string err = p.stderr_text();
    EXPECT_NE(err.find("identity '" + c.identity + "' may not " + c.action + " '" + c.topic + "'"), std::string::npos)
        << err;
  }
}

// Permissions changed after signing, and a certificate past its end date, are refused when the
// participant is created: by hipode's check (naming the file and the reason), and by the vendor
// itself when that check is left out (HIPODE_SECURITY_VENDOR_CHECKS_ONLY=1).
TEST_P(Security, TamperedPermissionsAndAnExpiredCertificateAreRefused) {
  const std::string logs = make_log_dir(test_name()), dir = logs + "/security";
  make_security(logs, dir, {"learn=consumer"});
  make_security(logs, dir, {"--expired", "old=consumer"}, "make-expired");
  // Widen learn's grant in the signed document: the signature no longer covers the content.
  const std::string permissions = dir + "/identities/learn/permissions.p7s";
  std::string text = read_text(permissions);
  const size_t at = text.find("<topic>hipode/status</topic>");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, std::string("<topic>hipode/status</topic>").size(), "<topic>*</topic>");
  std::ofstream(permissions) << text;

  struct Case {
    std::string identity, ours;
  };
  for (const Case& c : {Case{"learn", "does not verify"}, Case{"old", "certificate has expired"}}) {
    for (const bool vendor_only : {false, true}) {
      const std::string label = c.identity + (vendor_only ? "-vendor" : "-ours");
      hipode::runtime::ChildOptions options = hipode::runtime::ChildOptions::stopping_with_parent();
      if (vendor_only) options.environment.push_back("HIPODE_SECURITY_VENDOR_CHECKS_ONLY=1");
      hipode::runtime::ChildProcess p(
          kBin + "/hipode-verify-stream",
          bus_args(vendor(), domain(226)) +
              std::vector<std::string>{"--security", dir, "--identity", c.identity, "--timeout", "5"},
          logs + "/" + label + ".out", logs + "/" + label + ".err", label, options);
      EXPECT_EQ(p.wait(30s).value_or(-1), 2) << label << ":\n" << p.stderr_text();
      const std::string err = p.stderr_text();
      if (vendor_only) {
        EXPECT_NE(err.find("cannot create a participant"), std::string::npos) << label << ":\n" << err;
      } else {
        EXPECT_NE(err.find(c.ours), std::string::npos) << label << ":\n" << err;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Vendors, Security, ::testing::Values("fastdds", "cyclone"),
                         [](const auto& info) { return info.param; });

// The tiny pipeline as it is (both vendors) with security: refused before anything starts, with
// the reason and the upstream issue.
TEST(SecurityLaunch, AMixedVendorSecuredPipelineIsRefusedAtStart) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kBin + "/hipode-launch",
                   {kTiny, "--run-dir", run, "--set", "domain=228", "--set", "security.dir=" + run + "/security"}, logs,
                   "launch");
  EXPECT_EQ(launcher.wait(30s).value_or(-1), 2);
  const std::string err = launcher.stderr_text();
  EXPECT_NE(err.find("eProsima/Fast-DDS#3802"), std::string::npos) << err;
  EXPECT_NE(err.find("fastdds: augment/shard0"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(run + "/logs")) << "a stage was started";
}
