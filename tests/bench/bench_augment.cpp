// hipode-bench-augment: what the HIPODE augmenter costs and what it gives.
//   1. training steps/s of the whole step and of each model's update (one thread, hopper
//      shapes), beside the same step in PyTorch (torch_hipode_step.py) measured in this run, as a
//      user writes it and as a careful user tunes it (--tuned); the speed-up is against the faster;
//   2. synthetic transitions/s of generation (K candidates scored, inverse, forward check);
//   3. 1, 2 and 4 hipode-augment shards as processes on one dataset (default: 1M random-policy
//      hopper transitions, made once into --cache): wall time and quality (acceptance rate,
//      held-out model errors, value lift), each shard training --epochs over its part.
// Prints a table, or one JSON object with --json. Not a test: figures depend on the machine.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numeric>

#include "actors/rollout.hpp"
#include "data/d4rl_hdf5.hpp"
#include "hipode/hipode_augmenter.hpp"
#include "runtime/process_setup.hpp"
#include "support/process.hpp"
#include "tasks/task.hpp"

using namespace hipode;
using json = nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

#ifndef HIPODE_TORCH_HIPODE_PEER
#define HIPODE_TORCH_HIPODE_PEER "tests/bench/torch_hipode_step.py"
#endif

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

nn::TransitionDataset to_transitions(const data::Dataset& d, size_t rows) {
  nn::TransitionDataset t;
  t.obs_dim = int(d.shape.observation_dim);
  t.act_dim = int(d.shape.action_dim);
  rows = std::min(rows, d.size());
  t.reserve(rows);
  for (size_t i = 0; i < rows; ++i)
    t.add(d.observation(i).data(), d.action(i).data(), d.rewards[i], d.next_observation(i).data(), d.terminals[i] != 0);
  return t;
}

// OPENBLAS_CORETYPE stays unset (OpenBLAS picks its kernels from CPUID; the peer reports which): a
// forced core the CPU lacks (SkylakeX without AVX-512) dies of SIGILL.
json run_torch(const std::string& python, const std::string& script, const std::string& openblas, double seconds,
               bool tuned) {
  const std::string cmd = "env -u OPENBLAS_CORETYPE LD_PRELOAD=" + openblas +
                          " OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 " + python + " " + script +
                          " --threads 1 --seconds " + std::to_string(seconds) + (tuned ? " --tuned" : "") + " 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return {{"error", "popen failed"}};
  std::string out, last;
  char buf[4096];
  while (fgets(buf, sizeof buf, f)) {
    out += buf;
    last = buf;
  }
  const int rc = pclose(f);
  try {
    if (rc == 0) return json::parse(last);
  } catch (const std::exception&) {
  }
  return {{"error", "peer failed (is python3-torch installed? ./deploy/install-deps.sh --bench): " + out}};
}

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{"Benchmark of the HIPODE augmenter: training steps/s per model beside PyTorch, generation speed, and "
               "1/2/4 shards as processes on one dataset (wall time and quality)."};
  bool json_out = false, torch = true;
  std::string dataset, cache = "cache/bench", python = "/usr/bin/python3", script = HIPODE_TORCH_HIPODE_PEER,
              openblas = "/usr/lib/x86_64-linux-gnu/openblas-pthread/libopenblas.so.0";
  size_t rows = 1000000;
  double seconds = 5, epochs = 1;
  std::vector<int> shard_counts{1, 2, 4};
  app.add_flag("--json", json_out, "print one JSON object");
  app.add_option("--dataset", dataset, "D4RL HDF5 file for the shard runs (default: random hopper, --rows, in --cache)");
  app.add_option("--rows", rows, "rows of the generated default dataset")->capture_default_str();
  app.add_option("--cache", cache, "folder for the generated dataset and the shard runs")->capture_default_str();
  app.add_option("--seconds", seconds, "seconds of timed training steps (each side)")->capture_default_str();
  app.add_option("--epochs", epochs, "passes over its part each shard trains for (steps = epochs x rows / shards / 256)")
      ->capture_default_str();
  app.add_option("--shards", shard_counts, "shard counts to run")->delimiter(',')->capture_default_str();
  app.add_option("--python", python, "python with torch for the peer")->capture_default_str();
  app.add_option("--openblas", openblas, "OpenBLAS preloaded for the peer")->capture_default_str();
  app.add_flag("!--no-torch", torch, "skip the PyTorch peers");
  CLI11_PARSE(app, argc, argv);

  fs::create_directories(cache);
  json result;
  if (dataset.empty()) {
    dataset = (fs::path(cache) / ("hopper-random-" + std::to_string(rows) + ".hdf5")).string();
    if (!fs::exists(dataset)) {
      std::fprintf(stderr, "making %s (%zu random-policy hopper transitions)...\n", dataset.c_str(), rows);
      const auto t = Clock::now();
      data::write_d4rl(dataset, actors::record_random_rows(tasks::Task::make("hopper"), rows, 1, false));
      std::fprintf(stderr, "  %.1f s\n", seconds_since(t));
    }
  }
  const data::Dataset file = data::read_d4rl(dataset);
  result["dataset"] = {{"file", dataset}, {"rows", file.size()}};

  // ---- 1. training step, in process ----
  {
    augment::HipodeConfig c;
    c.train_steps = 1 << 30;
    augment::Augmenter a(c, to_transitions(file, 100000));
    for (int i = 0; i < 30; ++i) a.train_step();
    const augment::ModelSeconds before = a.model_seconds();
    const auto t = Clock::now();
    int64_t steps = 0;
    while (seconds_since(t) < seconds) {
      a.train_step();
      ++steps;
    }
    const double wall = seconds_since(t);
    const augment::ModelSeconds& m = a.model_seconds();
    auto per = [&](double after, double b) { return after > b ? steps / (after - b) : 0.0; };
    result["train"] = {{"steps_per_s", steps / wall},
                       {"model_steps_per_s",
                        {{"value", per(m.value, before.value)},
                         {"cvae", per(m.cvae, before.cvae)},
                         {"inverse", per(m.inverse, before.inverse)},
                         {"reward", per(m.reward, before.reward)},
                         {"termination", per(m.termination, before.termination)},
                         {"forward", per(m.forward, before.forward)}}},
                       {"batch_assembly_fraction", (m.batches - before.batches) / wall}};
    // ---- 2. generation ----
    a.calibrate();
    augment::SyntheticBatch out;
    const auto g = Clock::now();
    a.generate(0, 20000, out);
    const double gs = seconds_since(g);
    result["generate"] = {{"states", 20000}, {"candidates", c.candidates}, {"seconds", gs},
                          {"states_per_s", 20000 / gs}, {"synthetic_per_s", out.data.size() / gs},
                          {"candidates_per_s", 20000.0 * c.candidates / gs}};
  }
  if (torch) {
    double strongest = 0;
    for (const bool tuned : {false, true}) {
      const json t = run_torch(python, script, openblas, seconds, tuned);
      const std::string variant = tuned ? "tuned" : "plain";
      result["torch_" + variant] = t;
      if (t.contains("steps_per_s") && t["steps_per_s"].get<double>() > strongest) {
        strongest = t["steps_per_s"].get<double>();
        result["train"]["strongest_peer"] = variant;
      }
    }
    if (strongest > 0) result["train"]["speedup_vs_strongest_peer"] = result["train"]["steps_per_s"].get<double>() / strongest;
  }

  // ---- 3. shards as processes ----
  result["shards"] = json::array();
  const std::string exe = std::string(HIPODE_BIN_DIR) + "/hipode-augment";
  for (int n : shard_counts) {
    const std::string dir = (fs::path(cache) / ("shards-" + std::to_string(n))).string();
    fs::remove_all(dir);
    fs::create_directories(dir);
    const int64_t steps = std::max<int64_t>(1, int64_t(epochs * double(file.size()) / n / 256));
    std::vector<std::unique_ptr<testing::Process>> procs;
    const auto t = Clock::now();
    for (int k = 0; k < n; ++k)
      procs.push_back(std::make_unique<testing::Process>(
          exe,
          std::vector<std::string>{"--in", dataset, "--shard", std::to_string(k), "--shards", std::to_string(n),
                                   "--out-file", dir + "/synthetic-" + std::to_string(k) + ".hdf5", "--run-dir",
                                   dir + "/shard" + std::to_string(k), "--train-steps", std::to_string(steps), "--fresh",
                                   "--checkpoint-every", "0", "--json"},
          dir, "shard" + std::to_string(k)));
    bool ok = true;
    std::vector<json> js;
    for (auto& p : procs) {
      const auto rc = p->wait(std::chrono::hours(2));
      if (rc != 0) {
        ok = false;
        std::fprintf(stderr, "%s failed (%d):\n%s\n", p->label().c_str(), rc.value_or(-1), p->stderr_text().c_str());
        continue;
      }
      js.push_back(json::parse(p->last_stdout_line()));
    }
    const double wall = seconds_since(t);
    double accepted = 0, proposed = 0, lift = 0, fwd = 0, inv = 0, cvae = 0, train_s = 0, gen_s = 0, synth = 0;
    for (const auto& j : js) {
      accepted += j["accepted"].get<double>();
      proposed += j["proposed"].get<double>();
      lift += j["value_lift"].is_number() ? j["value_lift"].get<double>() * j["accepted"].get<double>() : 0.0;
      fwd += j["holdout"]["forward_rmse_median"].get<double>() / js.size();
      inv += j["holdout"]["inverse_mse"].get<double>() / js.size();
      cvae += j["holdout"]["cvae_recon"].get<double>() / js.size();
      train_s = std::max(train_s, j["train_seconds"].get<double>());
      gen_s = std::max(gen_s, j["generate_seconds"].get<double>());
      synth += j["synthetic"].get<double>();
    }
    result["shards"].push_back({{"shards", n},
                                {"ok", ok},
                                {"train_steps_per_shard", steps},
                                {"wall_seconds", wall},
                                {"max_train_seconds", train_s},
                                {"max_generate_seconds", gen_s},
                                {"synthetic", synth},
                                {"acceptance_rate", proposed > 0 ? accepted / proposed : 0.0},
                                {"value_lift", accepted > 0 ? lift / accepted : 0.0},
                                {"holdout_forward_rmse_median", fwd},
                                {"holdout_inverse_mse", inv},
                                {"holdout_cvae_recon", cvae}});
  }

  if (json_out) {
    std::printf("%s\n", result.dump().c_str());
    return 0;
  }
  const json& tr = result["train"];
  std::printf("HIPODE training step (hopper shapes, batch 256, one thread): %.1f steps/s\n", tr["steps_per_s"].get<double>());
  for (const char* variant : {"plain", "tuned"}) {
    const std::string key = std::string("torch_") + variant;
    if (!result.contains(key)) continue;
    const json& t = result[key];
    if (t.contains("steps_per_s"))
      std::printf("PyTorch %s, %s (BLAS: %s): %.1f steps/s\n", t["torch_version"].get<std::string>().c_str(), variant,
                  t.value("blas", json::object()).value("openblas_core", std::string("not OpenBLAS")).c_str(),
                  t["steps_per_s"].get<double>());
    else
      std::printf("PyTorch %s: %s\n", variant, t.value("error", std::string("failed")).c_str());
  }
  if (tr.contains("speedup_vs_strongest_peer"))
    std::printf("speed-up against the faster peer (%s): %.2fx\n", tr["strongest_peer"].get<std::string>().c_str(),
                tr["speedup_vs_strongest_peer"].get<double>());
  std::printf("%-12s %14s %16s %16s\n", "model", "hipode upd/s", "torch plain upd/s", "torch tuned upd/s");
  for (const auto& [k, v] : tr["model_steps_per_s"].items()) {
    std::printf("%-12s %14.1f", k.c_str(), v.get<double>());
    for (const char* variant : {"torch_plain", "torch_tuned"}) {
      double t = 0;
      if (result.contains(variant) && result[variant].contains("model_steps_per_s"))
        t = result[variant]["model_steps_per_s"].value(k, 0.0);
      std::printf(" %16.1f", t);
    }
    std::printf("\n");
  }
  const json& g = result["generate"];
  std::printf("generation: %.0f states/s, %.0f synthetic transitions/s, %.0f candidates/s\n",
              g["states_per_s"].get<double>(), g["synthetic_per_s"].get<double>(), g["candidates_per_s"].get<double>());
  std::printf("\n%zu-row dataset %s, %.2f epochs per shard:\n", file.size(), dataset.c_str(), epochs);
  std::printf("%6s %8s %8s %8s %9s %10s %9s %11s %10s\n", "shards", "steps", "wall s", "train s", "accept", "lift",
              "F rmse", "inverse mse", "synthetic");
  for (const auto& s : result["shards"])
    std::printf("%6d %8lld %8.1f %8.1f %8.1f%% %+10.3f %9.4f %11.5f %10.0f\n", s["shards"].get<int>(),
                (long long)s["train_steps_per_shard"].get<int64_t>(), s["wall_seconds"].get<double>(),
                s["max_train_seconds"].get<double>(), 100 * s["acceptance_rate"].get<double>(),
                s["value_lift"].get<double>(), s["holdout_forward_rmse_median"].get<double>(),
                s["holdout_inverse_mse"].get<double>(), s["synthetic"].get<double>());
  return 0;
}
