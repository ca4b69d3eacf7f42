// hipode-bench-train: training-step throughput of the learners (a program that prints
// figures, not a test). One thread. Beside each of our steps it runs two PyTorch peers with
// OpenBLAS preloaded (torch_td3bc_step.py): CORL's code as written (common/python/hipode_torch/learners.py:
// TD3+BC / IQL / CQL, BCQ's VAE) and the same math tuned as a careful user would
// (torch_tuned_steps.py, whose --check shows it is the same math); the speed-up is stated against
// the faster of the two. It measures this machine's FMA peak with a register-only loop so GFLOP/s
// can be read against it.
//
//   hipode-bench-train            # table
//   hipode-bench-train --json     # one JSON object
// Timings are the median of --repeats runs of --seconds each, ours alternating with the
// peers'; other processes on the cores lower all of them, so compare figures from one run.
#include <immintrin.h>
#include <csignal>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <functional>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "nn/learners/cql.hpp"
#include "nn/learners/iql.hpp"
#include "nn/learners/td3_bc.hpp"
#include "nn/models.hpp"
#include "runtime/process_setup.hpp"

#ifndef HIPODE_TORCH_PEER
#define HIPODE_TORCH_PEER "tests/bench/torch_td3bc_step.py"
#endif

namespace {

using namespace hipode::nn;
using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// ---- FMA peak: independent accumulators that never leave registers ---------------------

double measure_fma_peak_gflops(double seconds) {
#if defined(__AVX512F__)
  using Vec = __m512;
  constexpr int kLanes = 16;
  auto set1 = [](float x) { return _mm512_set1_ps(x); };
  auto fma = [](Vec a, Vec b, Vec c) { return _mm512_fmadd_ps(a, b, c); };
  auto sum = [](Vec v) { return _mm512_reduce_add_ps(v); };
#elif defined(__FMA__)
  using Vec = __m256;
  constexpr int kLanes = 8;
  auto set1 = [](float x) { return _mm256_set1_ps(x); };
  auto fma = [](Vec a, Vec b, Vec c) { return _mm256_fmadd_ps(a, b, c); };
  auto sum = [](Vec v) {
    alignas(32) float f[8];
    _mm256_store_ps(f, v);
    float s = 0;
    for (float x : f) s += x;
    return s;
  };
#else
  return 0.0;
#endif
#if defined(__AVX512F__) || defined(__FMA__)
  // 12 chains cover FMA latency x pipes (4 x 2 on current x86) with room to spare. Named
  // locals, not an array: GCC spilled the array to memory every iteration (12 stores per
  // 12 FMAs), which halved the measured peak.
  constexpr int kChains = 12;
  constexpr long kInner = 1 << 16;
  Vec c0 = set1(1.00f), c1 = set1(1.01f), c2 = set1(1.02f), c3 = set1(1.03f), c4 = set1(1.04f), c5 = set1(1.05f);
  Vec c6 = set1(1.06f), c7 = set1(1.07f), c8 = set1(1.08f), c9 = set1(1.09f), c10 = set1(1.10f), c11 = set1(1.11f);
  const Vec a = set1(0.9999999f), b = set1(1e-7f);  // x -> a x + b stays near 1: no overflow
  long iterations = 0;
  const auto start = Clock::now();
  double elapsed = 0;
  do {
    for (long k = 0; k < kInner; ++k) {
      c0 = fma(c0, a, b); c1 = fma(c1, a, b); c2 = fma(c2, a, b); c3 = fma(c3, a, b);
      c4 = fma(c4, a, b); c5 = fma(c5, a, b); c6 = fma(c6, a, b); c7 = fma(c7, a, b);
      c8 = fma(c8, a, b); c9 = fma(c9, a, b); c10 = fma(c10, a, b); c11 = fma(c11, a, b);
    }
    iterations += kInner;
    elapsed = seconds_since(start);
  } while (elapsed < seconds);
  const float total = sum(c0) + sum(c1) + sum(c2) + sum(c3) + sum(c4) + sum(c5) + sum(c6) + sum(c7) + sum(c8) +
                      sum(c9) + sum(c10) + sum(c11);
  volatile float sink = total;  // keep the loop alive
  (void)sink;
  return static_cast<double>(iterations) * kChains * kLanes * 2.0 / elapsed / 1e9;
#endif
}

// ---- Step timing ----------------------------------------------------------------------

struct Rate {
  double steps_per_s = 0;
  std::vector<double> all;
};

Rate time_steps(const std::function<void()>& step, int warmup, double seconds, int repeats) {
  for (int i = 0; i < warmup; ++i) step();
  Rate rate;
  for (int r = 0; r < repeats; ++r) {
    long steps = 0;
    const auto start = Clock::now();
    double elapsed = 0;
    do {
      step();
      ++steps;
      elapsed = seconds_since(start);
    } while (elapsed < seconds);
    rate.all.push_back(steps / elapsed);
  }
  std::vector<double> sorted = rate.all;
  std::sort(sorted.begin(), sorted.end());
  rate.steps_per_s = sorted[sorted.size() / 2];
  return rate;
}

TransitionDataset random_dataset(int obs_dim, int act_dim, int n, std::uint64_t seed) {
  Rng rng(seed);
  TransitionDataset data;
  data.obs_dim = obs_dim;
  data.act_dim = act_dim;
  std::vector<float> o(obs_dim), a(act_dim), no(obs_dim);
  for (int i = 0; i < n; ++i) {
    for (auto& x : o) x = rng.normal();
    for (auto& x : a) x = rng.uniform(-1.0f, 1.0f);
    for (auto& x : no) x = rng.normal();
    data.add(o.data(), a.data(), rng.normal(), no.data(), rng.uniform() < 0.01f);
  }
  return data;
}

struct Options {
  int obs = 11, act = 3, batch = 256, hidden = 256;
  double seconds = 2.0;
  int repeats = 3;
  bool json = false, torch = true;
  std::string python = "/usr/bin/python3";
  std::string openblas = "/usr/lib/x86_64-linux-gnu/openblas-pthread/libopenblas.so.0";
  std::string openblas_coretype;  // empty: OpenBLAS picks its kernels from CPUID
  std::string torch_script = HIPODE_TORCH_PEER;
  std::vector<std::string> steps{"td3_bc", "iql", "cql", "cvae"};  // which to time (e.g. one, under perf)
  bool wants(const std::string& step) const { return std::find(steps.begin(), steps.end(), step) != steps.end(); }
};

json rate_json(const Rate& r, double flops_per_step, double peak_gflops) {
  const double gflops = r.steps_per_s * flops_per_step / 1e9;
  return {{"steps_per_s", r.steps_per_s},
          {"steps_per_s_all", r.all},
          {"mflop_per_step", flops_per_step / 1e6},
          {"gflops", gflops},
          {"fraction_of_fma_peak", peak_gflops > 0 ? gflops / peak_gflops : 0.0}};
}

// A PyTorch peer as a child process answering "time <algo> <seconds>" on its stdin, so
// our repeats and its repeats alternate: load from other processes hits both alike.
// variant: "corl" (CORL's code as written) or "tuned" (torch_tuned_steps.py).
class TorchPeer {
 public:
  TorchPeer(const Options& o, const std::string& variant) : variant_(variant) {
    int to_child[2], from_child[2];
    if (pipe(to_child) != 0 || pipe(from_child) != 0) {
      error_ = "pipe() failed";
      return;
    }
    std::vector<std::string> args = {o.python, o.torch_script, "--serve", "--variant", variant, "--threads", "1",
                                      "--obs", std::to_string(o.obs), "--act", std::to_string(o.act),
                                      "--batch", std::to_string(o.batch), "--hidden", std::to_string(o.hidden)};
    command_ = "LD_PRELOAD=" + o.openblas +
               (o.openblas_coretype.empty() ? "" : " OPENBLAS_CORETYPE=" + o.openblas_coretype) +
               " OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1";
    for (const auto& a : args) command_ += " " + a;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(to_child[0], STDIN_FILENO);
      dup2(from_child[1], STDOUT_FILENO);
      close(to_child[1]);
      close(from_child[0]);
      setenv("LD_PRELOAD", o.openblas.c_str(), 1);
      if (o.openblas_coretype.empty())
        unsetenv("OPENBLAS_CORETYPE");
      else
        setenv("OPENBLAS_CORETYPE", o.openblas_coretype.c_str(), 1);
      setenv("OMP_NUM_THREADS", "1", 1);
      setenv("OPENBLAS_NUM_THREADS", "1", 1);
      setenv("MKL_NUM_THREADS", "1", 1);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(o.python.c_str(), argv.data());
      std::perror("execv");
      _exit(127);
    }
    close(to_child[0]);
    close(from_child[1]);
    to_ = fdopen(to_child[1], "w");
    from_ = fdopen(from_child[0], "r");
    if (pid_ < 0 || !to_ || !from_) {
      error_ = "cannot start the peer";
      return;
    }
    info_ = read_json();
    if (!info_.contains("torch_version"))
      error_ = "peer did not start (its stderr is above; is python3-torch installed?): " + command_;
  }
  ~TorchPeer() {
    if (to_) {
      if (ok()) std::fputs("quit\n", to_);
      std::fclose(to_);
    }
    if (from_) std::fclose(from_);
    if (pid_ > 0) waitpid(pid_, nullptr, 0);
  }
  bool ok() const { return error_.empty(); }
  const std::string& variant() const { return variant_; }
  const std::string& error() const { return error_; }
  const std::string& command() const { return command_; }
  const json& info() const { return info_; }

  // One timed repeat of `algo` in the peer; 0 if it failed.
  double time(const std::string& algo, double seconds) {
    if (!ok()) return 0.0;
    std::fprintf(to_, "time %s %.3f\n", algo.c_str(), seconds);
    std::fflush(to_);
    json j = read_json();
    if (!j.contains("steps_per_s")) {
      error_ = "peer failed on " + algo + ": " + j.dump();
      return 0.0;
    }
    return j["steps_per_s"].get<double>();
  }

 private:
  json read_json() {
    std::string line;
    std::array<char, 4096> buffer;
    while (std::fgets(buffer.data(), buffer.size(), from_)) {
      line += buffer.data();
      if (!line.empty() && line.back() == '\n') break;
    }
    try {
      return json::parse(line);
    } catch (const std::exception&) {
      return {{"output", line}};
    }
  }

  std::string variant_;
  pid_t pid_ = -1;
  FILE* to_ = nullptr;
  FILE* from_ = nullptr;
  std::string error_, command_;
  json info_;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

using Peers = std::vector<TorchPeer*>;  // the peers that started

// Our repeats alternate with the peers' repeats. Per peer variant v: torch_<v>_steps_per_s;
// the faster peer is "strongest_peer", and speedup_vs_strongest_peer is against it.
json bench_alternating(const std::string& algo, const std::function<void()>& step, int warmup, double flops,
                       const Options& o, double peak, const Peers& peers) {
  for (int i = 0; i < warmup; ++i) step();
  std::vector<double> ours;
  std::vector<std::vector<double>> theirs(peers.size());
  for (int r = 0; r < o.repeats; ++r) {
    ours.push_back(time_steps(step, 0, o.seconds, 1).steps_per_s);
    for (size_t p = 0; p < peers.size(); ++p)
      if (peers[p]->ok()) theirs[p].push_back(peers[p]->time(algo, o.seconds));
  }
  Rate rate{median(ours), ours};
  json j = rate_json(rate, flops, peak);
  double strongest = 0;
  for (size_t p = 0; p < peers.size(); ++p) {
    if (!peers[p]->ok() || theirs[p].size() != ours.size()) continue;
    const std::string key = "torch_" + peers[p]->variant();
    const double t = median(theirs[p]);
    j[key + "_steps_per_s"] = t;
    j[key + "_steps_per_s_all"] = theirs[p];
    j[key + "_gflops"] = t * flops / 1e9;
    if (t > strongest) {
      strongest = t;
      j["strongest_peer"] = peers[p]->variant();
    }
  }
  if (strongest > 0) j["speedup_vs_strongest_peer"] = rate.steps_per_s / strongest;
  return j;
}

template <typename LearnerT>
json bench_learner(const std::string& algo, LearnerT& learner, const TransitionDataset& data, const Options& o,
                   double peak, const Peers& peers) {
  Rng rng(1);
  Batch batch;
  auto step = [&] {
    sample_batch(data, learner.normalizer(), o.batch, rng, batch);
    learner.train_step(batch);
  };
  return bench_alternating(algo, step, algo == "cql" ? 3 : 20, learner.flops_per_step(o.batch), o, peak, peers);
}

json bench_cvae(const Options& o, double peak, const Peers& peers) {
  ParamLayout layout;
  CvaeSpec spec;
  spec.obs_dim = o.obs;
  spec.act_dim = o.act;
  spec.latent_dim = 2 * o.act;
  Cvae vae(spec, layout);
  Parameters params(layout);
  Rng rng(2);
  vae.init(params, rng);
  Adam adam({1e-3f}, layout);  // BCQ's VAE learning rate
  CvaeWorkspace ws;
  const TransitionDataset data = random_dataset(o.obs, o.act, 100000, 4);
  const StateNormalizer norm = StateNormalizer::identity(o.obs);
  Batch batch;
  Matrix noise(spec.latent_dim, o.batch);
  auto step = [&] {
    sample_batch(data, norm, o.batch, rng, batch);
    rng.fill_normal(noise);
    params.zero_grad();
    vae.loss(params, ws, batch.obs, batch.actions, noise, true);
    adam.step(params);
  };
  // forward + backward (dW and dX): three products per layer
  const double flops = 3.0 * 2.0 * vae.forward_macs_per_sample() * o.batch;
  json j = bench_alternating("cvae", step, 10, flops, o, peak, peers);
  j["config"] = {{"hidden", spec.hidden}, {"latent", spec.latent_dim}, {"batch", o.batch}};
  return j;
}

void print_table(const json& r) {
  std::printf("hipode-bench-train  (one thread; median of %d x %.1f s; obs %d, act %d, batch %d)\n",
              r["repeats"].get<int>(), r["seconds"].get<double>(), r["obs"].get<int>(), r["act"].get<int>(),
              r["batch"].get<int>());
  std::printf("FMA peak (register-only loop): %.1f GFLOP/s\n\n", r["fma_peak_gflops"].get<double>());
  std::printf("%-24s %9s %11s %8s %8s | %-22s %-22s %s\n", "step", "steps/s", "MFLOP/step", "GFLOP/s", "of peak",
              "CORL: steps/s GFLOP/s", "tuned: steps/s GFLOP/s", "speed-up vs the faster");
  for (const char* key : {"td3_bc", "iql", "cql", "cvae"}) {
    if (!r.contains(key)) continue;
    const json& x = r[key];
    std::printf("%-24s %9.1f %11.1f %8.1f %7.0f%% |", x["label"].get<std::string>().c_str(),
                x["steps_per_s"].get<double>(), x["mflop_per_step"].get<double>(), x["gflops"].get<double>(),
                100 * x["fraction_of_fma_peak"].get<double>());
    for (const char* variant : {"corl", "tuned"}) {
      const std::string k = std::string("torch_") + variant;
      if (x.contains(k + "_steps_per_s"))
        std::printf(" %13.1f %8.1f", x[k + "_steps_per_s"].get<double>(), x[k + "_gflops"].get<double>());
      else
        std::printf(" %22s", "-");
    }
    if (x.contains("speedup_vs_strongest_peer"))
      std::printf("  %6.2fx (%s)\n", x["speedup_vs_strongest_peer"].get<double>(),
                  x["strongest_peer"].get<std::string>().c_str());
    else
      std::printf("\n");
  }
  std::printf("\n");
  for (const json& t : r["torch"]) {
    const std::string variant = t.value("variant", std::string("?"));
    if (t.contains("error")) {
      std::printf("PyTorch peer %s: %s\n", variant.c_str(), t["error"].get<std::string>().c_str());
      continue;
    }
    const json blas = t.value("blas", json::object());
    const std::string core = blas.value("openblas_core", std::string());
    const std::string forced = blas.value("openblas_coretype_env", std::string());
    std::printf("PyTorch peer %s: PyTorch %s, %d thread, LD_PRELOAD=%s; BLAS running: %s (%s)\n", variant.c_str(),
                t["torch_version"].get<std::string>().c_str(), t["threads"].get<int>(),
                t["preloaded"].get<std::string>().c_str(),
                core.empty() ? "not OpenBLAS" : ("OpenBLAS, " + core + " kernels").c_str(),
                forced.empty() ? "picked from CPUID" : ("OPENBLAS_CORETYPE=" + forced).c_str());
  }
  if (r.contains("td3_bc_speedup_vs_strongest_peer"))
    std::printf("TD3+BC speed-up against the faster peer: %.2fx (goal >= 1.5x)\n",
                r["td3_bc_speedup_vs_strongest_peer"].get<double>());
}

}  // namespace

int main(int argc, char** argv) {
  hipode::runtime::prepare_process(argc, argv);  // huge pages, malloc thresholds (inherited by the peer)
  Eigen::setNbThreads(1);
  std::signal(SIGPIPE, SIG_IGN);  // a dead peer must turn into an error message, not kill us
  Options o;
  CLI::App app{"Training-step throughput of hipode's learners beside two PyTorch peers (CORL as written, and tuned)"};
  app.add_flag("--json", o.json, "print one JSON object instead of a table");
  app.add_option("--seconds", o.seconds, "seconds per timed repeat")->capture_default_str();
  app.add_option("--repeats", o.repeats, "timed repeats (the median is reported)")->capture_default_str();
  app.add_option("--batch", o.batch, "batch size")->capture_default_str();
  app.add_option("--obs", o.obs, "observation size (Hopper: 11)")->capture_default_str();
  app.add_option("--act", o.act, "action size (Hopper: 3)")->capture_default_str();
  app.add_flag("!--no-torch", o.torch, "skip the PyTorch peers");
  app.add_option("--python", o.python, "python interpreter with torch")->capture_default_str();
  app.add_option("--openblas", o.openblas, "OpenBLAS library preloaded into the peers")->capture_default_str();
  app.add_option("--openblas-coretype", o.openblas_coretype,
                 "OPENBLAS_CORETYPE for the peers (default: unset, OpenBLAS picks from CPUID; a core the CPU lacks, e.g. "
                 "SkylakeX without AVX-512, dies of SIGILL)");
  app.add_option("--steps", o.steps, "the steps to time")
      ->delimiter(',')
      ->check(CLI::IsMember({"td3_bc", "iql", "cql", "cvae"}))
      ->capture_default_str();
  app.add_option("--torch-script", o.torch_script, "the PyTorch peer script (run with --variant corl and tuned)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  json r;
  r["seconds"] = o.seconds;
  r["repeats"] = o.repeats;
  r["batch"] = o.batch;
  r["obs"] = o.obs;
  r["act"] = o.act;
  // Best of several short runs: another process taking the core only ever lowers a run.
  double peak = 0;
  for (int i = 0; i < 5; ++i) peak = std::max(peak, measure_fma_peak_gflops(0.2));
  r["fma_peak_gflops"] = peak;

  std::vector<std::unique_ptr<TorchPeer>> peers;
  Peers running;
  if (o.torch)
    for (const char* variant : {"corl", "tuned"}) {
      peers.push_back(std::make_unique<TorchPeer>(o, variant));
      if (peers.back()->ok()) running.push_back(peers.back().get());
    }

  const TransitionDataset data = random_dataset(o.obs, o.act, 100000, 3);
  const StateNormalizer norm = StateNormalizer::fit(data);
  if (o.wants("td3_bc")) {
    Td3BcConfig config;
    config.actor_hidden = config.critic_hidden = {o.hidden, o.hidden};
    Td3Bc learner(config, o.obs, o.act, norm);
    r["td3_bc"] = bench_learner("td3_bc", learner, data, o, peak, running);
    r["td3_bc"]["label"] = "td3_bc 256x256";
  }
  if (o.wants("iql")) {
    IqlConfig config;
    Iql learner(config, o.obs, o.act, norm);
    r["iql"] = bench_learner("iql", learner, data, o, peak, running);
    r["iql"]["label"] = "iql 256x256";
  }
  if (o.wants("cql")) {
    CqlConfig config;
    Cql learner(config, o.obs, o.act, norm);
    r["cql"] = bench_learner("cql", learner, data, o, peak, running);
    r["cql"]["label"] = "cql 3x256, 10 actions";
  }
  if (o.wants("cvae")) {
    r["cvae"] = bench_cvae(o, peak, running);
    r["cvae"]["label"] = "cvae 750x750 (BCQ)";
  }

  r["torch"] = json::array();
  if (!o.torch) r["torch"].push_back({{"error", "skipped (--no-torch)"}});
  for (const auto& peer : peers) {
    json t = peer->ok() ? peer->info() : json{{"error", peer->error()}};
    t["variant"] = peer->variant();
    t["command"] = peer->command();
    r["torch"].push_back(t);
  }
  if (r["td3_bc"].contains("speedup_vs_strongest_peer"))
    r["td3_bc_speedup_vs_strongest_peer"] = r["td3_bc"]["speedup_vs_strongest_peer"];

  if (o.json) std::cout << r.dump() << std::endl;
  else print_table(r);
  return 0;
}
