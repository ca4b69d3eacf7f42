// hipode-bench-soak: a long stream through the pipeline's receive paths, watching every process's
// memory. One producer (hipode-send-pattern, 100M transitions in 256-batches by default) -> two
// shard readers (an augmenter's receive path: the stream's batches, the episodes of shard k kept)
// and three learner readers (into a replay of fixed capacity, as a long-running learner's FIFO
// would be), each its own process on the real bus. Every process's resident memory is sampled each
// second; after the warm-up its slope is fitted by least squares: a leak shows as a slope, flat is
// the goal. Each reader must end complete (every batch, digest-checked): 0 lost. Not a test: it
// prints figures (--json for one object), writes the samples as CSV and a PNG of them.
//
// The same binary plays the readers (--role shard|learner): the StreamReader and batch checks are
// the ones hipode-augment and hipode-learn use; only what is kept differs (a bounded ring, so the
// memory that should stay flat can).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numeric>
#include <thread>

#include "bus/bus.hpp"
#include "bus/stream.hpp"
#include "plot/plot.hpp"
#include "support/process.hpp"

using hipode::testing::Process;
using nlohmann::json;
using namespace std::chrono_literals;
namespace bus = hipode::bus;
namespace msg = hipode::msg;
namespace fs = std::filesystem;

namespace {

const std::string kBin = HIPODE_BIN_DIR;
constexpr uint32_t kObs = 11, kAction = 3;  // hopper

// A replay of fixed capacity: the oldest rows are overwritten, nothing is allocated once it is full.
struct Ring {
  explicit Ring(size_t capacity)
      : capacity(capacity), obs(capacity * kObs), actions(capacity * kAction), rewards(capacity),
        next_obs(capacity * kObs), terminals(capacity) {}
  void add(const msg::TransitionBatch& b, uint32_t i) {
    const size_t at = next % capacity;
    std::copy_n(&b.obs[size_t(i) * kObs], kObs, &obs[at * kObs]);
    std::copy_n(&b.actions[size_t(i) * kAction], kAction, &actions[at * kAction]);
    rewards[at] = b.rewards[i];
    std::copy_n(&b.next_obs[size_t(i) * kObs], kObs, &next_obs[at * kObs]);
    terminals[at] = b.terminals[i];
    ++next;
  }
  size_t capacity;
  uint64_t next = 0;  // rows ever added
  std::vector<float> obs, actions, rewards, next_obs;
  std::vector<uint8_t> terminals;
};

// A reader process: --role shard (keeps episode_id % shards == index) or learner (keeps all).
int run_reader(const std::string& role, uint32_t index, uint32_t shards, const bus::BusConfig& config,
               size_t capacity, double timeout_s) {
  auto participant = bus::make_participant(config);
  bus::StreamReaderOptions options;
  options.stream = "real";
  options.reader_name = config.participant_name;
  options.obs_dim = kObs;
  options.action_dim = kAction;
  options.expected_writers = 1;
  bus::StreamReader reader(*participant, options);
  Ring ring(capacity);
  std::printf("ready\n");
  std::fflush(stdout);
  std::vector<msg::TransitionBatch> got;
  const auto start = std::chrono::steady_clock::now();
  while (!reader.done() && std::chrono::steady_clock::now() - start < std::chrono::duration<double>(timeout_s)) {
    got.clear();
    reader.poll(got, 50ms);
    for (const auto& b : got)
      for (uint32_t i = 0; i < b.count; ++i)
        if (role == "learner" || uint64_t(b.episode_ids[i]) % shards == index) ring.add(b, i);
  }
  if (reader.done()) reader.settle(5s);
  const bus::StreamReport report = reader.report();
  uint64_t duplicates = 0, repaired = 0, missing = 0;
  for (const auto& w : report.writers) {
    duplicates += w.duplicates;
    repaired += w.retransmissions;
    for (const auto& m : w.missing) missing += m.last - m.first + 1;
  }
  json j{{"role", role},
         {"index", index},
         {"complete", report.complete},
         {"transitions_accepted", report.transitions_accepted},
         {"batches_rejected", report.batches_rejected},
         {"rows_kept", ring.next},
         {"batches_missing", missing},
         {"duplicates", duplicates},
         {"repaired", repaired},
         {"summary", report.summary()}};
  std::printf("%s\n", j.dump().c_str());
  return report.complete ? 0 : 1;
}

// Resident set size of `pid` in MB (VmRSS), or NaN once it is gone.
double rss_mb(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return NAN;
}

struct Fit {
  double slope_mb_per_s = 0;
  size_t points = 0;
};

// Least-squares slope of y over t, for the samples at t >= from.
Fit slope(const std::vector<double>& t, const std::vector<double>& y, double from) {
  double n = 0, st = 0, sy = 0, stt = 0, sty = 0;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] < from || !std::isfinite(y[i])) continue;
    n += 1;
    st += t[i];
    sy += y[i];
    stt += t[i] * t[i];
    sty += t[i] * y[i];
  }
  const double den = n * stt - st * st;
  return {n >= 3 && den > 0 ? (n * sty - st * sy) / den : 0.0, size_t(n)};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Soak: a long accounted stream (producer -> 2 shard readers + 3 learner replays, separate processes) with every\n"
      "process's memory sampled each second; prints each one's slope after warm-up (flat is the goal) and that\n"
      "nothing was lost."};
  uint64_t transitions = 100000000;
  uint32_t batch = 256;
  double max_minutes = 60, warmup = 0.2;
  size_t replay = 1000000;
  int domain = 152;
  std::string writer_vendor = "fastdds";
  std::vector<std::string> reader_vendors{"cyclone", "fastdds", "cyclone", "fastdds", "cyclone"};
  bool as_json = false;
  // Reader mode (started by the soak itself).
  std::string role, vendor;
  uint32_t index = 0;
  double reader_timeout_s = 7200;
  app.add_option("--transitions", transitions, "transitions to stream")->capture_default_str();
  app.add_option("--batch", batch, "transitions per batch")->capture_default_str()->check(CLI::Range(1u, 65536u));
  app.add_option("--max-minutes", max_minutes, "stop the producer after this long (the readers then end incomplete)")
      ->capture_default_str();
  app.add_option("--warmup", warmup, "share of the run left out of the slope (start-up, replays filling)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.9));
  app.add_option("--replay", replay, "rows each reader's ring keeps")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain")->capture_default_str();
  app.add_option("--writer-vendor", writer_vendor, "the producer's vendor")->capture_default_str();
  app.add_option("--reader-vendors", reader_vendors, "vendors of shard 0, shard 1, learner 0, 1, 2")
      ->capture_default_str()
      ->expected(5);
  app.add_flag("--json", as_json, "print one JSON object of the figures");
  app.add_option("--role", role, "internal: run as a reader (shard or learner)")->group("");
  app.add_option("--index", index, "internal: the reader's index")->group("");
  app.add_option("--vendor", vendor, "internal: the reader's vendor")->group("");
  app.add_option("--reader-timeout", reader_timeout_s, "internal: a reader's time limit in seconds")->group("");
  CLI11_PARSE(app, argc, argv);
  for (const std::string& v : reader_vendors)
    if (!bus::parse_vendor(v)) {
      std::cerr << "--reader-vendors: '" << v << "' is not fastdds or cyclone\n";
      return 2;
    }
  if (!bus::parse_vendor(writer_vendor)) {
    std::cerr << "--writer-vendor: '" << writer_vendor << "' is not fastdds or cyclone\n";
    return 2;
  }

  if (!role.empty()) {
    if ((role != "shard" && role != "learner") || !bus::parse_vendor(vendor)) {
      std::cerr << "--role must be shard or learner, --vendor fastdds or cyclone\n";
      return 2;
    }
    spdlog::set_level(spdlog::level::warn);
    bus::BusConfig config = bus::BusConfig::from_environment();
    config.vendor = *bus::parse_vendor(vendor);
    config.domain_id = uint32_t(domain);
    config.network = bus::Network::Loopback;
    config.participant_name = "soak/" + role + std::to_string(index);
    try {
      return run_reader(role, index, 2, config, replay, reader_timeout_s);
    } catch (const std::exception& e) {
      std::cerr << config.participant_name << ": " << e.what() << "\n";
      return 2;
    }
  }

  const std::string logs = hipode::testing::make_log_dir("bench-soak");
  const std::string self = fs::canonical("/proc/self/exe").string();
  struct Member {
    std::string name, vendor;
    std::unique_ptr<Process> process;
    std::vector<double> rss;
  };
  std::vector<Member> members;
  const char* roles[] = {"shard", "shard", "learner", "learner", "learner"};
  const uint32_t indices[] = {0, 1, 0, 1, 2};
  for (int i = 0; i < 5; ++i) {
    const std::string name = std::string(roles[i]) + std::to_string(indices[i]);
    std::vector<std::string> args{"--role", roles[i], "--index", std::to_string(indices[i]), "--vendor",
                                  reader_vendors[size_t(i)], "--domain", std::to_string(domain),
                                  "--replay", std::to_string(replay), "--reader-timeout",
                                  std::to_string(max_minutes * 60 + 300)};
    members.push_back({name, reader_vendors[size_t(i)],
                       std::make_unique<Process>(self, args, logs, name), {}});
  }
  for (auto& m : members)
    if (!m.process->wait_for_line("ready", 30s)) {
      std::cerr << m.name << " did not start; see " << logs << "\n";
      return 1;
    }
  members.push_back(
      {"producer", writer_vendor,
       std::make_unique<Process>(
           kBin + "/hipode-send-pattern",
           std::vector<std::string>{"--dds", writer_vendor, "--domain", std::to_string(domain), "--log-level", "warn",
                                    "--name", "produce/shard0", "--cycle", "--batch", std::to_string(batch),
                                    "--transitions", std::to_string(transitions), "--wait-readers", "5",
                                    "--expect-readers", "5", "--linger", "120", "--json"},
           logs, "producer"),
       {}});

  std::vector<double> times;
  const auto start = std::chrono::steady_clock::now();
  auto next = start;
  bool stopped_at_limit = false;
  for (;;) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    times.push_back(t);
    bool running = false;
    for (auto& m : members) {
      const bool alive = !m.process->poll().has_value();
      m.rss.push_back(alive ? rss_mb(m.process->pid()) : NAN);
      running |= alive;
    }
    if (!running) break;
    if (!stopped_at_limit && t > max_minutes * 60) {
      members.back().process->kill(SIGINT);
      stopped_at_limit = true;
    }
    if (!as_json && times.size() % 30 == 0) {
      std::fprintf(stderr, "soak: %.0f s;", t);
      for (const auto& m : members) std::fprintf(stderr, " %s %.0f MB", m.name.c_str(), m.rss.back());
      std::fprintf(stderr, "\n");
    }
    next += 1s;
    std::this_thread::sleep_until(next);
  }
  const double seconds = times.back();

  // The figures: per process, RSS after warm-up, at the end, its peak and slope.
  json out;
  out["transitions"] = transitions;
  out["batch"] = batch;
  out["seconds"] = seconds;
  out["transitions_per_s"] = transitions / seconds;
  out["stopped_at_limit"] = stopped_at_limit;
  out["replay_rows"] = replay;
  out["processes"] = json::array();
  // Bookkeeping that grows by design: a reader keeps 9 bytes per batch (a seq bitmap and digests),
  // the producer 16 (what each batch was, to make it again).
  const double batches_per_10m = 1e7 / batch;
  bool all_complete = true;
  uint64_t lost = 0;
  std::vector<hipode::plot::Series> series;
  if (!as_json)
    std::printf("%-9s %-8s %12s %10s %9s %12s %17s %19s %s\n", "process", "vendor", "rss_warm_MB", "rss_end_MB",
                "peak_MB", "slope_MB/h", "MB_per_10M_trans", "by_design_per_10M", "result");
  const double from = seconds * warmup;
  for (auto& m : members) {
    const Fit fit = slope(times, m.rss, from);
    double warm = NAN, end = NAN, peak = 0;
    for (size_t i = 0; i < times.size(); ++i) {
      if (!std::isfinite(m.rss[i])) continue;
      if (times[i] >= from && !std::isfinite(warm)) warm = m.rss[i];
      end = m.rss[i];
      peak = std::max(peak, m.rss[i]);
    }
    const double per_10m = fit.slope_mb_per_s * seconds / (double(transitions) / 1e7);
    const double by_design = batches_per_10m * (m.name == "producer" ? 16 : 9) / 1e6;
    json result;
    std::string verdict;
    try {
      result = json::parse(m.process->last_stdout_line());
      if (m.name != "producer") {
        all_complete &= result.value("complete", false);
        lost += result.value("batches_missing", 0ull);
        // Complete and exactly the producer's count: nothing missing and nothing handed out twice.
        verdict = result.value("complete", false) ? "complete" : "INCOMPLETE";
        if (result.value("transitions_accepted", 0ull) != transitions) {
          verdict += ", " + std::to_string(result.value("transitions_accepted", 0ull)) + " transitions";
          all_complete = false;
        }
      } else {
        verdict = "published " + std::to_string(result.value("transitions", 0ull));
      }
    } catch (const std::exception&) {
      verdict = "no report (see " + logs + ")";
      all_complete = false;
    }
    out["processes"].push_back({{"name", m.name}, {"vendor", m.vendor}, {"rss_after_warmup_mb", warm},
                                {"rss_end_mb", end}, {"rss_peak_mb", peak},
                                {"slope_mb_per_hour", fit.slope_mb_per_s * 3600}, {"mb_per_10m_transitions", per_10m},
                                {"by_design_mb_per_10m_transitions", by_design}, {"samples_fitted", fit.points},
                                {"report", result}});
    if (!as_json)
      std::printf("%-9s %-8s %12.1f %10.1f %9.1f %12.2f %17.3f %19.3f %s\n", m.name.c_str(), m.vendor.c_str(), warm,
                  end, peak, fit.slope_mb_per_s * 3600, per_10m, by_design, verdict.c_str());
    hipode::plot::Series s{m.name + " (" + m.vendor + ")", {}, {}};
    for (size_t i = 0; i < times.size(); ++i)
      if (std::isfinite(m.rss[i])) {
        s.x.push_back(times[i]);
        s.y.push_back(m.rss[i]);
      }
    series.push_back(std::move(s));
  }
  out["all_complete"] = all_complete;
  out["batches_lost"] = lost;
  // The samples, for a closer look.
  std::ofstream csv(logs + "/rss.csv");
  csv << "seconds";
  for (const auto& m : members) csv << "," << m.name;
  csv << "\n";
  for (size_t i = 0; i < times.size(); ++i) {
    csv << times[i];
    for (const auto& m : members) csv << "," << (std::isfinite(m.rss[i]) ? std::to_string(m.rss[i]) : "");
    csv << "\n";
  }
  try {
    hipode::plot::line_chart(logs + "/rss.png", series,
                             {.title = "Resident memory per process, " + std::to_string(transitions / 1000000) +
                                       "M transitions (slope fitted after " + std::to_string(int(warmup * 100)) + "%)",
                              .x_label = "seconds",
                              .y_label = "RSS (MB)"});
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
  }
  out["logs"] = logs;
  if (as_json) {
    std::cout << out.dump() << std::endl;
  } else {
    std::printf("%llu transitions in %.0f s (%.0f/s), %s, %llu batches lost; samples %s/rss.csv, plot %s/rss.png\n",
                static_cast<unsigned long long>(transitions), seconds, transitions / seconds,
                all_complete ? "every reader complete" : "NOT every reader complete", static_cast<unsigned long long>(lost),
                logs.c_str(), logs.c_str());
  }
  return all_complete && !stopped_at_limit ? 0 : 1;
}
