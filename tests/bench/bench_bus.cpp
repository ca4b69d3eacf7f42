// hipode-bench-bus: transitions/s and MB/s of accounted transition streams for
// every vendor pair and batch size, each beside ddsperf's figure for the same
// payload size measured in the same run (Cyclone's own tool: the transport
// ceiling), and the Fast DDS -> Fast DDS rows also beside Fast DDS's own rate on the
// same fastdds.xml (hipode-bench-fastdds-peer). Writer and reader are separate processes (hipode-send-pattern
// --cycle, hipode-verify-stream), as in a pipeline. Not a test: it prints figures.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>
#include <iostream>
#include <thread>

#include "bus/messages.hpp"
#include "ddsperf.hpp"
#include "support/process.hpp"

using hipode::bench::Rate;
using hipode::bench::ddsperf;
using hipode::testing::Process;
using nlohmann::json;
using namespace std::chrono_literals;

namespace {

const std::string kBin = HIPODE_BIN_DIR;
constexpr uint32_t kObs = 11, kAction = 3;  // hopper

size_t payload_bytes(uint32_t batch) {
  hipode::msg::TransitionBatch b;
  b.resize(batch, kObs, kAction);
  return b.payload_bytes();
}

struct Run {
  std::string writer, reader;
  uint32_t batch = 0;
  uint64_t transitions = 0;
  bool ok = false;
  double transitions_per_s = 0, megabytes_per_s = 0;
  uint64_t repaired = 0;
};

Run stream_run(const std::string& writer, const std::string& reader, uint32_t batch, uint64_t transitions, int domain,
               const std::string& qos_dir, const std::string& logs) {
  // Both processes read the QoS folder measured (ddsperf reads its cyclone-loopback.xml).
  const std::vector<std::string> common{"--domain", std::to_string(domain), "--log-level", "warn", "--qos-dir", qos_dir};
  const std::string label = writer + "-" + reader + "-b" + std::to_string(batch);
  std::vector<std::string> rargs{"--dds", reader, "--json", "--timeout", "300"};
  rargs.insert(rargs.end(), common.begin(), common.end());
  Process r(kBin + "/hipode-verify-stream", rargs, logs, label + "-reader");
  r.wait_for_line("ready", 60s);
  std::vector<std::string> wargs{"--dds", writer, "--cycle", "--batch", std::to_string(batch), "--transitions",
                                 std::to_string(transitions), "--wait-readers", "1", "--expect-readers", "1"};
  wargs.insert(wargs.end(), common.begin(), common.end());
  Process w(kBin + "/hipode-send-pattern", wargs, logs, label + "-writer");
  Run run{writer, reader, batch, transitions};
  if (!r.wait(320s)) {
    std::cerr << label << ": reader did not finish; see " << logs << "\n";
    return run;
  }
  w.wait(30s);
  try {
    const json j = json::parse(r.last_stdout_line());
    run.ok = j.value("ok", false);
    run.transitions_per_s = j.value("transitions_per_s", 0.0);
    run.megabytes_per_s = j.value("megabytes_per_s", 0.0);
    for (const auto& x : j["writers"]) run.repaired += x.value("retransmissions", 0);
  } catch (const std::exception& e) {
    std::cerr << label << ": no report (" << e.what() << ")\n";
  }
  return run;
}

std::string fmt_number(double value, int decimals) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

// Fast DDS's own rate for `size`-byte samples on the same fastdds.xml (hipode-bench-fastdds-peer):
// the Fast DDS -> Fast DDS rows' peer, as ddsperf is Cyclone's. MB/s, 0 if it failed.
double fastdds_own_rate(size_t size, uint64_t samples, int domain, const std::string& qos_dir, const std::string& logs) {
  const std::vector<std::string> common{"--size", std::to_string(size), "--samples", std::to_string(samples),
                                        "--domain", std::to_string(domain), "--qos-dir", qos_dir};
  std::vector<std::string> sargs{"sub"}, pargs{"pub"};
  sargs.insert(sargs.end(), common.begin(), common.end());
  pargs.insert(pargs.end(), common.begin(), common.end());
  const std::string label = "fastdds-peer-" + std::to_string(size);
  Process sub(kBin + "/hipode-bench-fastdds-peer", sargs, logs, label + "-sub");
  sub.wait_for_line("ready", 60s);
  Process pub(kBin + "/hipode-bench-fastdds-peer", pargs, logs, label + "-pub");
  if (!sub.wait(320s)) {
    std::cerr << label << ": the Fast DDS peer did not finish; see " << logs << "\n";
    return 0;
  }
  pub.wait(60s);
  try {
    const json j = json::parse(sub.last_stdout_line());
    return j.value("ok", false) ? j.value("megabytes_per_s", 0.0) : 0.0;
  } catch (const std::exception& e) {
    std::cerr << label << ": no report (" << e.what() << ")\n";
    return 0;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Bus throughput for every Fast DDS / Cyclone DDS pair and batch size, beside ddsperf."};
  std::vector<uint32_t> batches{1, 64, 256, 1024};
  double scale = 1.0;
  int domain = 150, ddsperf_seconds = 5;
  bool as_json = false;
  std::string qos_dir = HIPODE_QOS_DIR;
  std::vector<std::string> pair_names{"fastdds:fastdds", "cyclone:cyclone", "fastdds:cyclone", "cyclone:fastdds"};
  app.add_option("--batch", batches, "batch sizes (transitions per sample)")->capture_default_str();
  app.add_option("--scale", scale, "multiplies the transitions per run (seconds of streaming at 1)")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain for the runs")->capture_default_str();
  app.add_option("--ddsperf-seconds", ddsperf_seconds, "seconds of each ddsperf measurement")->capture_default_str();
  app.add_option("--qos-dir", qos_dir, "hipode's QoS folder (a copy with other settings: to measure them)")
      ->capture_default_str();
  app.add_option("--pairs", pair_names, "writer:reader vendor pairs to run")
      ->delimiter(',')
      ->check([](const std::string& p) -> std::string {
        const auto colon = p.find(':');
        auto vendor = [](const std::string& v) { return v == "fastdds" || v == "cyclone"; };
        if (colon == std::string::npos || !vendor(p.substr(0, colon)) || !vendor(p.substr(colon + 1)))
          return "'" + p + "' is not writer:reader with fastdds or cyclone each, e.g. fastdds:cyclone";
        return "";
      })
      ->capture_default_str();
  app.add_flag("--json", as_json, "print one JSON object of the figures");
  CLI11_PARSE(app, argc, argv);

  const std::string logs = hipode::testing::make_log_dir("bench-bus");
  std::vector<std::pair<std::string, std::string>> pairs;
  for (const auto& p : pair_names) pairs.emplace_back(p.substr(0, p.find(':')), p.substr(p.find(':') + 1));
  json out;
  out["payload"] = {{"obs_dim", kObs}, {"action_dim", kAction}, {"bytes_per_transition", payload_bytes(1)}};
  out["runs"] = json::array();
  if (!as_json)
    std::printf("%-8s %-8s %6s %10s %14s %10s %14s %10s %8s %12s %8s %9s\n", "writer", "reader", "batch", "payload_B",
                "transitions/s", "MB/s", "ddsperf_smp/s", "ddsperf_MB/s", "of_dds%", "fastdds_MB/s", "of_fast%",
                "repaired");
  for (uint32_t batch : batches) {
    const size_t bytes = payload_bytes(batch);
    const Rate peer = ddsperf(bytes, domain, ddsperf_seconds, qos_dir, logs);
    // Seconds of streaming at the rates seen on this machine, so the figure is
    // the steady state (ddsperf's is a median of per-second rates), not the start.
    const uint64_t transitions =
        static_cast<uint64_t>(scale * (batch == 1 ? 200000 : batch <= 64 ? 5000000 : batch <= 256 ? 15000000 : 25000000));
    for (const auto& [w, r] : pairs) {
      const Run run = stream_run(w, r, batch, transitions, domain + 1, qos_dir, logs);
      const double ratio = peer.megabytes_per_s > 0 ? run.megabytes_per_s / peer.megabytes_per_s : 0.0;
      // Fast DDS -> Fast DDS also beside Fast DDS itself, the same number of samples.
      const bool fast_pair = w == "fastdds" && r == "fastdds";
      const double fast_own =
          fast_pair ? fastdds_own_rate(bytes, transitions / batch, domain + 3, qos_dir, logs) : 0.0;
      const double of_fast = fast_own > 0 ? run.megabytes_per_s / fast_own : 0.0;
      json row{{"writer", w}, {"reader", r}, {"batch", batch}, {"payload_bytes", bytes},
               {"transitions", transitions}, {"ok", run.ok}, {"transitions_per_s", run.transitions_per_s},
               {"megabytes_per_s", run.megabytes_per_s}, {"repaired_batches", run.repaired},
               {"ddsperf_samples_per_s", peer.samples_per_s}, {"ddsperf_megabytes_per_s", peer.megabytes_per_s},
               {"fraction_of_ddsperf", ratio}};
      if (fast_pair) {
        row["fastdds_own_megabytes_per_s"] = fast_own;
        row["fraction_of_fastdds_own"] = of_fast;
      }
      out["runs"].push_back(row);
      if (!as_json) {
        const std::string own = fast_pair ? fmt_number(fast_own, 1) : "-";
        const std::string own_ratio = fast_pair ? fmt_number(100 * of_fast, 0) + "%" : "-";
        std::printf("%-8s %-8s %6u %10zu %14.0f %10.1f %14.0f %10.1f %7.0f%% %12s %8s %9llu%s\n", w.c_str(), r.c_str(),
                    batch, bytes, run.transitions_per_s, run.megabytes_per_s, peer.samples_per_s, peer.megabytes_per_s,
                    100 * ratio, own.c_str(), own_ratio.c_str(), static_cast<unsigned long long>(run.repaired),
                    run.ok ? "" : "  (FAILED)");
      }
      std::fflush(stdout);
    }
  }
  if (as_json) std::cout << out.dump() << std::endl;
  else std::printf("logs: %s\n", logs.c_str());
  return 0;
}
