// hipode-dashboard as a whole process, looked at in a real browser (headless chromium driven over
// its DevTools protocol, tests/support/browser.hpp): a running tiny pipeline (every stage on the
// page, a learner's new score on the page within 2 s of its report, a screenshot kept in the
// test's logs), requests it must refuse, a thousand connections at once, finished runs, ports
// browsers refuse.
// DDS domains 126..129, one per test.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "bus/bus.hpp"
#include "bus/status.hpp"
#include "support/browser.hpp"
#include "support/process.hpp"

using namespace hipode;
using namespace std::chrono_literals;
using hipode::testing::Browser;
using hipode::testing::DumpOnFailure;
using hipode::testing::make_log_dir;
using hipode::testing::Process;
using nlohmann::json;
namespace fs = std::filesystem;
namespace asio = boost::asio;
using tcp = asio::ip::tcp;

namespace {

const std::string kBin = HIPODE_BIN_DIR;
const std::string kDashboard = kBin + "/hipode-dashboard";
const std::string kLaunch = kBin + "/hipode-launch";
const std::string kTiny = std::string(HIPODE_SOURCE_DIR) + "/tests/pipeline/pipelines/tiny.yaml";
const std::string kProduceRecord = std::string(HIPODE_SOURCE_DIR) + "/tests/pipeline/pipelines/produce-record.yaml";

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(info->test_suite_name()) + "." + info->name();
}

// Starts hipode-dashboard and returns its URL from its "ready <url>" line.
std::string start_dashboard(Process& p) {
  const auto line = p.wait_for_line("ready ", 60s);
  if (!line) throw std::runtime_error("hipode-dashboard did not say ready: " + p.stderr_text());
  return line->substr(6);
}

uint16_t port_of(const std::string& url) { return uint16_t(std::stoi(url.substr(url.rfind(':') + 1))); }

// One request on a new connection, as bytes; the whole answer, until the server closes or 5 s.
std::string http_exchange(uint16_t port, const std::string& request) {
  asio::io_context io;
  tcp::socket socket(io);
  socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  // A server that refuses a request may stop reading it: the answer comes all the same.
  boost::system::error_code write_error;
  asio::write(socket, asio::buffer(request), write_error);
  std::string answer;
  char buffer[4096];
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  socket.non_blocking(true);
  while (std::chrono::steady_clock::now() < deadline) {
    boost::system::error_code ec;
    const size_t n = socket.read_some(asio::buffer(buffer), ec);
    if (ec == asio::error::would_block) {
      std::this_thread::sleep_for(5ms);
      continue;
    }
    if (ec) break;
    answer.append(buffer, n);
    if (answer.find("\r\n\r\n") != std::string::npos && answer.find("Connection: close") == std::string::npos &&
        answer.find("Content-Length:") != std::string::npos) {
      const size_t header_end = answer.find("\r\n\r\n") + 4;
      const size_t length = std::stoul(answer.substr(answer.find("Content-Length:") + 15));
      if (answer.size() >= header_end + length) break;
    }
  }
  return answer;
}

int status_of(const std::string& answer) { return answer.size() > 12 ? std::stoi(answer.substr(9, 3)) : -1; }

std::string get(uint16_t port, const std::string& path) {
  return http_exchange(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
}

bus::BusConfig bus_config(int domain) {
  bus::BusConfig c = bus::BusConfig::from_environment();
  c.vendor = bus::Vendor::Cyclone;
  c.domain_id = uint32_t(domain);
  c.network = bus::Network::Loopback;
  return c;
}

std::string js_string(const std::string& s) { return json(s).dump(); }

// An experiment's learner record (experiments/README.md) with 5 evaluations scoring scale x k + seed.
void write_learn_record(const std::string& results, const std::string& dataset, const std::string& condition, int seed,
                        double scale) {
  json evaluations = json::array();
  for (int k = 1; k <= 5; ++k) evaluations.push_back({{"step", 1000 * k}, {"score", scale * k + seed}, {"return_mean", 1}});
  const fs::path p = fs::path(results) / dataset / "td3bc" / condition / ("s" + std::to_string(seed) + ".json");
  fs::create_directories(p.parent_path());
  std::ofstream(p) << json{{"kind", "learn"}, {"dataset", dataset}, {"learner", "td3bc"},
                           {"condition", condition}, {"seed", seed}, {"evaluations", evaluations}}.dump();
}

// A network namespace of the test's own, its loopback up; removed with the object.
struct NetworkNamespace {
  explicit NetworkNamespace(const std::string& ns) : name(ns) {
    if (std::system(("ip netns add " + name + " && ip netns exec " + name + " ip link set lo up").c_str()) != 0)
      throw std::runtime_error("cannot make the network namespace " + name);
  }
  ~NetworkNamespace() { std::system(("ip netns del " + name + " 2>/dev/null").c_str()); }
  int exec(const std::string& command) const { return std::system(("ip netns exec " + name + " " + command).c_str()); }
  std::string name;
};

}  // namespace

TEST(Dashboard, ShowsARunningPipelineLiveAndANewScoreWithinTwoSeconds) {
  if (hipode::testing::chromium_path().empty()) GTEST_SKIP() << "chromium is not installed";
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process board(kDashboard, {"--dds", "fastdds", "--domain", "126", "--network", "loopback", "--port", "0", "--title", "tiny"},
                logs, "dashboard");
  DumpOnFailure dump_board{&board};
  const std::string url = start_dashboard(board);
  // The test is also a learner (below): its report writer matched with the dashboard before the
  // pipeline starts, since the launcher (the other reader) may have ended with the pipeline by then.
  auto participant = bus::make_participant(bus_config(126));
  auto reports = participant->writer<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
  // Measured from a matched writer: discovery is not the dashboard's latency.
  for (int i = 0; i < 400 && reports.matched_readers() < 1; ++i) std::this_thread::sleep_for(50ms);
  ASSERT_GE(reports.matched_readers(), 1u) << "the dashboard reads learner reports";
  Process launcher(kLaunch, {kTiny, "--run-dir", run, "--set", "domain=126", "--timeout", "150"}, logs, "launch");
  DumpOnFailure dump{&launcher};
  Browser browser(logs);
  browser.navigate(url);
  EXPECT_TRUE(browser.wait_until("document.getElementById('connection').dataset.connection === 'live'", 20s));

  // Every stage of the pipeline appears as a node of the graph (the late learner starts after the first).
  for (const char* stage : {"augment/shard0", "augment/shard1", "learn/td3bc-real", "learn/td3bc-hipode", "produce", "learn/late"})
    EXPECT_TRUE(browser.wait_until("document.querySelector('[data-stage=" + js_string(stage) + "]')", 150s))
        << stage << " never appeared on the page";
  for (const char* stream : {"real", "synthetic"})
    EXPECT_TRUE(browser.wait_until("document.querySelector('[data-stream=" + js_string(stream) + "]')", 10s)) << stream;

  // A score reported on the bus is on the page within 2 s: the test is a learner here.
  double slowest = 0;
  for (int i = 0; i < 3; ++i) {
    msg::LearnerReport r;
    r.learner = "test/probe";
    r.algorithm = "td3bc";
    r.step = uint64_t(100 * (i + 1));
    r.normalized_score = 40.25f + float(i);
    r.best_normalized_score = r.normalized_score;
    const auto sent = std::chrono::steady_clock::now();
    reports.write(r);
    const std::string shown = "(document.querySelector('[data-learner=\"test/probe\"] [data-score]') || {dataset: {}}).dataset.score === '" +
                              std::to_string(40.25 + i).substr(0, 5) + "'";
    ASSERT_TRUE(browser.wait_until(shown, 10s)) << "score " << r.normalized_score << " never shown";
    slowest = std::max(slowest, std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count());
  }
  std::cout << "slowest report-to-page: " << slowest << " s" << std::endl;
  EXPECT_LT(slowest, 2.0);
  browser.screenshot(logs + "/dashboard-running.png");

  ASSERT_EQ(launcher.wait(150s).value_or(-1), 0);
  // The end as the page shows it: learners scored, augmenters' figures, every stream clean.
  for (const char* learner : {"learn/td3bc-real", "learn/td3bc-hipode", "learn/late"})
    EXPECT_TRUE(browser.wait_until("(document.querySelector('[data-learner=" + js_string(learner) +
                                       "] [data-score]') || {dataset: {}}).dataset.score > ''",
                                   10s))
        << learner;
  EXPECT_EQ(browser.evaluate("document.querySelector('[data-learner=\"learn/td3bc-hipode\"]').cells[2].textContent"),
            "real + synthetic");
  EXPECT_EQ(browser.evaluate("document.querySelector('[data-learner=\"learn/td3bc-real\"]').cells[2].textContent"), "real only");
  for (const char* shard : {"augment/shard0", "augment/shard1"})
    EXPECT_TRUE(browser.wait_until("isFinite(parseFloat(document.querySelector('[data-augmenter=" + js_string(shard) +
                                       "] [data-value-lift]').dataset.valueLift))",
                                   10s))
        << shard << "'s value lift is not on the page";
  EXPECT_TRUE(browser.wait_until("document.querySelector('[data-stage=\"produce\"]').dataset.state === 'done'", 10s));
  EXPECT_EQ(browser.evaluate("document.querySelector('[data-stream-row=\"real\"] [data-rejected]').dataset.rejected"), "0");
  EXPECT_EQ(browser.evaluate("document.querySelectorAll('#chart polyline').length"), 4) << "3 learners and the probe";
  browser.screenshot(logs + "/dashboard-finished.png");
  for (const char* png : {"/dashboard-running.png", "/dashboard-finished.png"}) {
    std::ifstream f(logs + png, std::ios::binary);
    char magic[8] = {};
    f.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << png;
    EXPECT_GT(fs::file_size(logs + png), 20000u) << png;
  }
}

TEST(Dashboard, RefusesWhatIsNotAPageRequestAndOutlivesAThousandConnections) {
  const std::string logs = make_log_dir(test_name());
  Process board(kDashboard, {"--dds", "cyclone", "--domain", "127", "--network", "loopback", "--port", "0"}, logs, "dashboard");
  DumpOnFailure dump{&board};
  const uint16_t port = port_of(start_dashboard(board));
  EXPECT_EQ(status_of(get(port, "/")), 200);
  EXPECT_EQ(status_of(get(port, "/api/state")), 200);
  EXPECT_EQ(status_of(get(port, "/no/such/page")), 404);
  EXPECT_EQ(status_of(get(port, "/../../etc/passwd")), 404);
  EXPECT_EQ(status_of(http_exchange(port, "GET / HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(100000, 'a') + "\r\n\r\n")), 431);
  EXPECT_EQ(status_of(http_exchange(port, "POST /api/state HTTP/1.1\r\nHost: x\r\nContent-Length: 5000\r\n\r\n" + std::string(5000, 'b'))), 413);
  EXPECT_EQ(status_of(http_exchange(port, "DELETE / HTTP/1.1\r\nHost: x\r\n\r\n")), 405);
  EXPECT_EQ(status_of(http_exchange(port, "HELLO\r\n\r\n")), 400);
  EXPECT_EQ(status_of(http_exchange(port, "GET / HTTP/1.1\r\nContent-Length: -3\r\n\r\n")), 400);

  // A thousand connections at once: 400 idle, 400 asking for the state on a kept-alive
  // connection, 200 subscribed to the events. The dashboard answers a new one all the while.
  rlimit limit{};
  getrlimit(RLIMIT_NOFILE, &limit);
  limit.rlim_cur = limit.rlim_max;
  setrlimit(RLIMIT_NOFILE, &limit);
  ASSERT_GE(limit.rlim_cur, 1200u) << "this test needs 1 200 file descriptors";
  asio::io_context io;
  std::vector<std::unique_ptr<tcp::socket>> sockets;
  const tcp::endpoint at(asio::ip::make_address("127.0.0.1"), port);
  for (int i = 0; i < 1000; ++i) {
    auto s = std::make_unique<tcp::socket>(io);
    s->connect(at);
    if (i >= 400 && i < 800) asio::write(*s, asio::buffer(std::string("GET /api/state HTTP/1.1\r\nHost: x\r\n\r\n")));
    if (i >= 800) asio::write(*s, asio::buffer(std::string("GET /events HTTP/1.1\r\nHost: x\r\n\r\n")));
    sockets.push_back(std::move(s));
  }
  const auto asked = std::chrono::steady_clock::now();
  const std::string health = get(port, "/api/health");
  const double answer_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count();
  ASSERT_EQ(status_of(health), 200) << health;
  const json counts = json::parse(health.substr(health.find("\r\n\r\n") + 4));
  EXPECT_GE(counts.at("open").get<int>(), 1000) << counts.dump();
  EXPECT_EQ(counts.at("subscribers"), 200) << counts.dump();
  EXPECT_LT(answer_s, 2.0) << "a new request waited behind the thousand";
  // Those that asked got their answer.
  for (int i = 400; i < 800; i += 40) {
    sockets[i]->non_blocking(false);
    char head[12] = {};
    asio::read(*sockets[i], asio::buffer(head));
    EXPECT_EQ(std::string(head, 12), "HTTP/1.1 200") << i;
  }
  for (auto& s : sockets) s->close();
  sockets.clear();
  EXPECT_EQ(board.poll(), std::nullopt) << "the dashboard died";
  // The connections are gone from its count too.
  json after;
  for (int i = 0; i < 100; ++i) {
    const std::string h = get(port, "/api/health");
    after = json::parse(h.substr(h.find("\r\n\r\n") + 4));
    if (after.at("open").get<int>() <= 1 && after.at("subscribers") == 0) break;
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_LE(after.at("open").get<int>(), 1) << after.dump();
  EXPECT_EQ(after.at("subscribers"), 0) << after.dump();
  board.kill(SIGTERM);
  EXPECT_EQ(board.wait(20s).value_or(-1), 0) << "SIGTERM is a clean stop";
}

TEST(Dashboard, ShowsFinishedRunsWithSeedsAggregatedAndRefusesAFolderWithoutRuns) {
  if (hipode::testing::chromium_path().empty()) GTEST_SKIP() << "chromium is not installed";
  const std::string logs = make_log_dir(test_name()), results = logs + "/results";
  for (int seed = 0; seed < 3; ++seed) {
    write_learn_record(results, "hopper-medium-replay", "real", seed, 4.0);
    write_learn_record(results, "hopper-medium-replay", "hipode", seed, 5.0);
  }
  write_learn_record(results, "walker2d-medium-replay", "real", 0, 3.0);
  Process board(kDashboard, {"--run", results, "--port", "0"}, logs, "dashboard");
  DumpOnFailure dump{&board};
  const std::string url = start_dashboard(board);
  Browser browser(logs);
  browser.navigate(url);
  ASSERT_TRUE(browser.wait_until("document.querySelectorAll('#chart polyline').length === 3", 20s));
  // A chart per dataset and learner, a line per condition; a band where there are several seeds.
  EXPECT_EQ(browser.evaluate("document.querySelectorAll('#chart .panel').length"), 2);
  EXPECT_EQ(browser.evaluate("document.querySelectorAll('[data-panel=\"hopper-medium-replay · td3bc\"] polyline').length"), 2);
  EXPECT_EQ(browser.evaluate("document.querySelectorAll('#chart polygon').length"), 2) << "one band per group of 3 seeds";
  EXPECT_EQ(browser.evaluate("document.getElementById('connection').dataset.connection"), "finished run");
  // Last evaluation's mean over seeds 0..2: scale x 5 + 1.
  EXPECT_EQ(browser.evaluate("document.querySelector('[data-learner=\"hopper-medium-replay td3bc hipode\"] [data-score]').dataset.score"),
            "26");
  EXPECT_EQ(browser.evaluate("document.querySelector('[data-learner=\"hopper-medium-replay td3bc real\"]').cells[2].textContent"), "3");
  browser.screenshot(logs + "/dashboard-results.png");
  EXPECT_GT(fs::file_size(logs + "/dashboard-results.png"), 10000u);
  board.kill(SIGTERM);
  EXPECT_EQ(board.wait(20s).value_or(-1), 0);

  fs::create_directories(logs + "/empty");
  Process refused(kDashboard, {"--run", logs + "/empty", "--port", "0"}, logs, "refused");
  EXPECT_EQ(refused.wait(20s).value_or(-1), 2);
  EXPECT_NE(refused.stderr_text().find("no run in it"), std::string::npos) << refused.stderr_text();
}

// Browsers refuse to load pages from some ports (the Fetch Standard's bad ports; chromium's
// ERR_UNSAFE_PORT), and the kernel gives some of them as ephemeral ports: a dashboard on port
// 3659 showed chromium an empty page (a CI failure of the test above). In a namespace whose
// ephemeral ports are 6665..6670, five of them refused by browsers, any port must be 6670; one
// asked for by name that browsers refuse is an error saying so.
TEST(Dashboard, NeverServesOnAPortBrowsersRefuse) {
  if (geteuid() != 0 || !fs::exists("/usr/sbin/ip")) GTEST_SKIP() << "a network namespace needs root and iproute2";
  const std::string logs = make_log_dir(test_name()), results = logs + "/results";
  write_learn_record(results, "hopper-medium-replay", "real", 0, 4.0);
  const NetworkNamespace ns("hipode-badport-" + std::to_string(getpid()));
  ASSERT_EQ(ns.exec("sysctl -q -w net.ipv4.ip_local_port_range='6665 6670'"), 0);
  for (int i = 0; i < 4; ++i) {
    Process board("/usr/sbin/ip", {"netns", "exec", ns.name, kDashboard, "--run", results, "--port", "0"}, logs,
                  "dashboard-" + std::to_string(i));
    DumpOnFailure dump{&board};
    EXPECT_EQ(start_dashboard(board), "http://127.0.0.1:6670/");
    board.kill(SIGTERM);
    EXPECT_EQ(board.wait(20s).value_or(-1), 0);
  }
  Process named("/usr/sbin/ip", {"netns", "exec", ns.name, kDashboard, "--run", results, "--port", "6666"}, logs, "named");
  EXPECT_EQ(named.wait(20s).value_or(-1), 2);
  EXPECT_NE(named.stderr_text().find("browsers refuse to load pages from port 6666"), std::string::npos)
      << named.stderr_text();
  // The premise, in chromium: it will not even try such a port.
  if (hipode::testing::chromium_path().empty()) return;
  Browser browser(logs);
  try {
    browser.navigate("http://127.0.0.1:6666/");
    ADD_FAILURE() << "chromium loaded a page from port 6666";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ERR_UNSAFE_PORT"), std::string::npos) << e.what();
  }
}

TEST(Dashboard, StartedByTheLauncherBesideItsPipelineAndNeverItsReasonToFail) {
  const std::string logs = make_log_dir(test_name()), run = logs + "/run";
  Process launcher(kLaunch, {kProduceRecord, "--run-dir", run, "--set", "domain=128", "--dashboard", "0", "--dashboard-linger", "60"},
                   logs, "launch");
  DumpOnFailure dump{&launcher};
  std::string url;
  for (int i = 0; i < 600 && url.empty() && launcher.running(); ++i) {
    const std::string err = launcher.stderr_text();
    if (const size_t at = err.find("hipode-launch: dashboard: "); at != std::string::npos)
      url = err.substr(at + 26, err.find(' ', at + 26) - at - 26);
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_FALSE(url.empty()) << "the launcher printed no dashboard URL";
  // Once the summary is out the dashboard still serves (--dashboard-linger): it saw every stage end.
  ASSERT_TRUE(launcher.wait_for_line("results: ", 120s).has_value()) << launcher.stderr_text();
  json state;
  bool all_done = false;
  for (int i = 0; i < 100 && !all_done; ++i) {
    const std::string answer = get(port_of(url), "/api/state");
    state = json::parse(answer.substr(answer.find("\r\n\r\n") + 4), nullptr, false);
    all_done = state.is_object();
    // produce-record.yaml's producer has hipode-produce's default name on the bus.
    for (const char* stage : {"produce/shard0", "record/a", "record/b"}) {
      bool done = false;
      if (state.is_object())
        for (const auto& c : state.at("components")) done |= c.at("name") == stage && c.at("state") == "done";
      all_done = all_done && done;
    }
    if (!all_done) std::this_thread::sleep_for(100ms);
  }
  EXPECT_TRUE(all_done) << state.dump();
  EXPECT_EQ(state.value("title", ""), "produce-record");
  launcher.kill(SIGINT);  // ends the lingering
  EXPECT_EQ(launcher.wait(30s).value_or(-1), 0) << "the pipeline's result, not the interrupted linger";
  std::ifstream in(run + "/summary.json");
  const json summary = json::parse(in);
  EXPECT_EQ(summary.at("dashboard"), url);

  // A port already taken: the launcher says so and runs the pipeline all the same.
  asio::io_context io;
  tcp::acceptor taken(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
  const std::string port = std::to_string(taken.local_endpoint().port());
  Process second(kLaunch, {kProduceRecord, "--run-dir", logs + "/run2", "--set", "domain=128", "--dashboard", port},
                 logs, "launch-taken-port");
  DumpOnFailure dump_second{&second};
  EXPECT_EQ(second.wait(120s).value_or(-1), 0);
  EXPECT_NE(second.stderr_text().find("the dashboard did not start"), std::string::npos) << second.stderr_text();
  EXPECT_NE(second.stderr_text().find("choose another --port"), std::string::npos) << second.stderr_text();
}
