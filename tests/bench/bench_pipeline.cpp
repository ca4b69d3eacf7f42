// hipode-bench-pipeline: the data path of a pipeline end to end, as processes. A hopper D4RL file
// (default 1M random-policy transitions, made once into --cache) goes hipode-produce -> the bus ->
// N hipode-learn replays (default 3); then again with two shards' synthetic streams added (two more
// files published with --origin synthetic, as a recorded augmenter's streams). The learners train
// one step and evaluate one episode: what is measured is receiving.
//
// Per phase: the wall time from starting the producers to the last producer's exit (it exits once
// every learner has reported every stream complete: the data is in all replays, accounted), each
// producer's publish rate, each learner's receive time (first batch to every stream done) and
// rate, beside ddsperf's sample rate for the same batch payload over the same Cyclone
// configuration, measured in this run (the bus ceiling, one reader). Goal: 1M transitions into 3
// learners in under 5 s. Not a test: it prints figures (--json for one JSON object).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "actors/rollout.hpp"
#include "bus/messages.hpp"
#include "data/d4rl_hdf5.hpp"
#include "ddsperf.hpp"
#include "runtime/process_setup.hpp"
#include "support/process.hpp"
#include "tasks/task.hpp"

using namespace hipode;
using json = nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

namespace {

const std::string kBin = HIPODE_BIN_DIR;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A random-policy hopper file of `rows` transitions in `cache`, made once (seed: its episodes' resets).
std::string dataset_file(const std::string& cache, const std::string& stem, std::size_t rows, std::uint64_t seed) {
  const std::string path = (fs::path(cache) / (stem + "-" + std::to_string(rows) + ".hdf5")).string();
  if (!fs::exists(path)) {
    std::fprintf(stderr, "making %s (%zu random-policy hopper transitions)...\n", path.c_str(), rows);
    const auto t = Clock::now();
    data::write_d4rl(path, actors::record_random_rows(tasks::Task::make("hopper"), rows, seed, false));
    std::fprintf(stderr, "  %.1f s\n", seconds_since(t));
  }
  return path;
}

struct Stream {
  std::string file, name, origin, writer;
};

struct Options {
  std::size_t rows = 1000000, synthetic_rows = 500000;
  int learners = 3, batch = 256, domain = 230;  // ports above the default ephemeral range (docs/bus.md)
  std::string vendor = "fastdds", cache = "cache/bench", qos_dir = HIPODE_QOS_DIR;
  int ddsperf_seconds = 5;
};

json last_json(const testing::Process& p) {
  try {
    return json::parse(p.last_stdout_line());
  } catch (const std::exception&) {
    return json{{"error", "no JSON line: " + p.stderr_text()}};
  }
}

// One phase: the learners subscribed to every stream, then the producers, all on one domain.
json run_phase(const Options& o, const std::string& phase, const std::vector<Stream>& streams, const std::string& logs) {
  const std::string domain = std::to_string(o.domain);
  const std::string dir = logs + "/" + phase;
  fs::create_directories(dir);
  std::vector<std::string> synthetic_args;
  for (const auto& s : streams)
    if (s.origin == "synthetic") synthetic_args.insert(synthetic_args.end(), {"--synthetic-stream", s.name});
  std::vector<std::unique_ptr<testing::Process>> learners;
  for (int i = 0; i < o.learners; ++i) {
    const std::string name = "learn/bench" + std::to_string(i);
    std::vector<std::string> args{"--algo", "td3bc", "--name", name, "--dds", o.vendor, "--domain", domain,
                                  "--qos-dir", o.qos_dir, "--log-level", "warn", "--steps", "1", "--eval-every", "1",
                                  "--eval-episodes", "1", "--run-dir", dir + "/learn" + std::to_string(i), "--fresh",
                                  "--progress-every", "60", "--json"};
    args.insert(args.end(), synthetic_args.begin(), synthetic_args.end());
    if (!synthetic_args.empty())  // wait for all of it: receiving is what is measured
      args.insert(args.end(), {"--min-synthetic", std::to_string(2 * o.synthetic_rows)});
    learners.push_back(std::make_unique<testing::Process>(kBin + "/hipode-learn", args, dir, "learn" + std::to_string(i)));
  }
  std::vector<std::unique_ptr<testing::Process>> producers;
  const auto start = Clock::now();
  for (const auto& s : streams) {
    std::vector<std::string> args{s.file, "--stream", s.name, "--origin", s.origin, "--name", s.writer, "--dds", o.vendor,
                                  "--domain", domain, "--qos-dir", o.qos_dir, "--log-level", "warn", "--batch",
                                  std::to_string(o.batch), "--wait-readers", std::to_string(o.learners),
                                  "--expect-readers", std::to_string(o.learners), "--linger", "120", "--json"};
    if (s.origin == "synthetic") args.insert(args.end(), {"--generator-id", s.writer});
    std::string label = "produce-" + s.name;  // produce-real, produce-synthetic-shard0, ...
    std::replace(label.begin(), label.end(), '/', '-');
    producers.push_back(std::make_unique<testing::Process>(kBin + "/hipode-produce", args, dir, label));
  }
  json out{{"phase", phase}, {"producers", json::array()}, {"learners", json::array()}};
  bool ok = true;
  for (std::size_t i = 0; i < producers.size(); ++i) {
    const auto rc = producers[i]->wait(300s);
    const json j = last_json(*producers[i]);
    ok = ok && rc == 0 && j.value("complete_readers", 0) >= o.learners;
    out["producers"].push_back({{"stream", streams[i].name},
                                {"exit", rc ? json(*rc) : json("timeout")},
                                {"transitions", j.value("transitions", 0)},
                                {"read_seconds", j.value("read_seconds", 0.0)},
                                {"publish_seconds", j.value("seconds", 0.0)},
                                {"publish_transitions_per_s", j.value("transitions_per_s", 0.0)},
                                {"complete_readers", j.value("complete_readers", 0)},
                                {"replay_requests", j.value("replay_requests", 0)}});
  }
  out["wall_seconds"] = seconds_since(start);
  std::uint64_t total = 0;
  for (const auto& p : out["producers"]) total += p["transitions"].get<std::uint64_t>();
  out["transitions"] = total;
  for (int i = 0; i < o.learners; ++i) {
    const auto rc = learners[i]->wait(300s);
    const json j = last_json(*learners[i]);
    const std::uint64_t received = j.value("real_received", 0ull) + j.value("synthetic_received", 0ull);
    const double receive = j.contains("receive_seconds") && j["receive_seconds"].is_number()
                               ? j["receive_seconds"].get<double>() : 0.0;
    ok = ok && rc == 0 && j.value("complete", false) && received == total;
    out["learners"].push_back({{"name", j.value("name", "")},
                               {"exit", rc ? json(*rc) : json("timeout")},
                               {"complete", j.value("complete", false)},
                               {"received", received},
                               {"receive_seconds", receive},
                               {"receive_transitions_per_s", receive > 0 ? double(received) / receive : 0.0}});
  }
  out["ok"] = ok;
  out["transitions_per_s_into_every_learner"] = double(total) / out["wall_seconds"].get<double>();
  if (!ok) std::fprintf(stderr, "%s: not every stream reached every learner complete; logs: %s\n", phase.c_str(), dir.c_str());
  return out;
}

void print_phase(const json& p, double ceiling) {
  std::printf("\n%s: %llu transitions into every learner in %.2f s (%.0f transitions/s)%s\n",
              p["phase"].get<std::string>().c_str(), (unsigned long long)p["transitions"].get<std::uint64_t>(),
              p["wall_seconds"].get<double>(), p["transitions_per_s_into_every_learner"].get<double>(),
              p["ok"].get<bool>() ? "" : "  (INCOMPLETE)");
  std::printf("  %-22s %12s %10s %16s %10s\n", "stage", "transitions", "seconds", "transitions/s", "of ceiling");
  for (const auto& x : p["producers"])
    std::printf("  %-22s %12llu %10.2f %16.0f %9.0f%%\n", ("produce " + x["stream"].get<std::string>()).c_str(),
                (unsigned long long)x["transitions"].get<std::uint64_t>(), x["publish_seconds"].get<double>(),
                x["publish_transitions_per_s"].get<double>(),
                ceiling > 0 ? 100 * x["publish_transitions_per_s"].get<double>() / ceiling : 0.0);
  for (const auto& x : p["learners"])
    std::printf("  %-22s %12llu %10.2f %16.0f %9.0f%%\n", ("receive " + x["name"].get<std::string>()).c_str(),
                (unsigned long long)x["received"].get<std::uint64_t>(), x["receive_seconds"].get<double>(),
                x["receive_transitions_per_s"].get<double>(),
                ceiling > 0 ? 100 * x["receive_transitions_per_s"].get<double>() / ceiling : 0.0);
}

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  Options o;
  bool as_json = false;
  CLI::App app{"End-to-end data path: a hopper file -> hipode-produce -> N hipode-learn replays, then with two "
               "synthetic streams added; wall time and transitions/s per stage beside ddsperf (the bus ceiling)."};
  app.add_option("--rows", o.rows, "real transitions (a random-policy hopper file, made once into --cache)")
      ->capture_default_str();
  app.add_option("--synthetic-rows", o.synthetic_rows, "transitions of each of the two synthetic streams")
      ->capture_default_str();
  app.add_option("--learners", o.learners, "hipode-learn processes, each receiving every stream")
      ->check(CLI::Range(1, 16))
      ->capture_default_str();
  app.add_option("--batch", o.batch, "transitions per batch (hipode-produce --batch)")->capture_default_str();
  app.add_option("--dds", o.vendor, "DDS vendor of every process")
      ->check(CLI::IsMember({"fastdds", "cyclone"}))
      ->capture_default_str();
  app.add_option("--domain", o.domain, "DDS domain of the runs (ddsperf: the next one)")->capture_default_str();
  app.add_option("--cache", o.cache, "folder of the generated files")->capture_default_str();
  app.add_option("--qos-dir", o.qos_dir, "hipode's QoS folder")->capture_default_str();
  app.add_option("--ddsperf-seconds", o.ddsperf_seconds, "seconds of the ddsperf measurement")->capture_default_str();
  app.add_flag("--json", as_json, "print one JSON object");
  CLI11_PARSE(app, argc, argv);

  fs::create_directories(o.cache);
  const std::string logs = testing::make_log_dir("bench-pipeline");
  const std::string real = dataset_file(o.cache, "hopper-random", o.rows, 1);
  const std::vector<Stream> real_only{{real, "real", "real", "produce/shard0"}};
  std::vector<Stream> mixed = real_only;
  for (int k = 0; k < 2; ++k)
    mixed.push_back({dataset_file(o.cache, "hopper-random-synthetic" + std::to_string(k), o.synthetic_rows, 10 + k),
                     "synthetic/shard" + std::to_string(k), "synthetic", "augment/shard" + std::to_string(k)});

  msg::TransitionBatch sample;
  sample.resize(uint32_t(o.batch), 11, 3);
  const std::size_t payload = sample.payload_bytes();
  const bench::Rate peer = bench::ddsperf(payload, o.domain + 1, o.ddsperf_seconds, o.qos_dir, logs);
  const double ceiling = peer.samples_per_s * o.batch;  // transitions/s

  json r{{"rows", o.rows}, {"synthetic_rows", o.synthetic_rows}, {"learners", o.learners}, {"batch", o.batch},
         {"vendor", o.vendor}, {"payload_bytes", payload},
         {"ddsperf", {{"samples_per_s", peer.samples_per_s}, {"megabytes_per_s", peer.megabytes_per_s},
                      {"transitions_per_s", ceiling}}},
         {"phases", json::array()}};
  r["phases"].push_back(run_phase(o, "real", real_only, logs));
  r["phases"].push_back(run_phase(o, "real+synthetic", mixed, logs));
  r["goal"] = "1M transitions into 3 learners in under 5 s";
  r["real_phase_under_5_s"] = r["phases"][0]["ok"].get<bool>() && r["phases"][0]["wall_seconds"].get<double>() < 5.0;

  if (as_json) {
    std::cout << r.dump() << std::endl;
  } else {
    std::printf("hipode-bench-pipeline: %d learners, %s, batch %d (%zu B); bus ceiling (ddsperf, one reader): %.0f "
                "transitions/s (%.0f MB/s)\n",
                o.learners, o.vendor.c_str(), o.batch, payload, ceiling, peer.megabytes_per_s);
    for (const auto& p : r["phases"]) print_phase(p, ceiling);
    std::printf("\ngoal (1M transitions into 3 learners in under 5 s): %s\nlogs: %s\n",
                r["real_phase_under_5_s"].get<bool>() ? "met" : "NOT met", logs.c_str());
  }
  bool ok = true;
  for (const auto& p : r["phases"]) ok = ok && p["ok"].get<bool>();
  return ok ? 0 : 1;
}
