// hipode-collect: rolls a policy in a task and writes the transitions as a D4RL-format HDF5
// file and/or publishes them on the bus. Deterministic by --seed: episode i starts from
// reset seed number i of a generator seeded by --seed, the random policy draws from its own
// generator seeded by --seed.
// Policies:
//   random          uniform actions in the control range (D4RL's "random" behaviour)
//   actor:<file>    the deterministic actor of a TD3+BC checkpoint (common/nn records
//                   "actor.values" and "normalizer"; --actor-hidden must match its layers)
// A new policy kind is one more branch in actors::make_policy() (common/actors/policies.cpp).
// Segments (--segment, repeatable): one run collects several policies one after the other,
// e.g. a medium-replay-like file (random, then weaker, then medium actors with noise):
//   --segment policy=random,steps=20000
//   --segment policy=actor:deploy/behaviour/hopper/actor-s00120000.ckpt,steps=40000,noise=0.3,sample=1
// keys: policy (as --policy), steps, noise (std of Gaussian noise added to every action, then
// clipped to the control range), sample (1: the actor file's tanh-Gaussian policy is sampled,
// as SAC explored; needs a hipode-train-behaviour actor file), name (a label for the metadata).
// Episodes never span segments: the episode running at a segment's end is cut off there and
// its last row marked as a time-out (the last segment's last episode keeps no flag, as D4RL's
// files end). Segment k > 0 draws its policy and noise from generators seeded by (--seed, k);
// episode resets continue the one sequence of reset seeds over all segments.
// Exit code: 0 done, 1 bad arguments or checkpoint, 2 other error, 3 readers did not report the
// whole stream, 4 interrupted.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <csignal>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "actors/policies.hpp"
#include "actors/rollout.hpp"
#include "bus/cli.hpp"
#include "data/d4rl_hdf5.hpp"
#include "runtime/announce.hpp"
#include "runtime/process_setup.hpp"
#include "streaming/dataset_stream.hpp"

using namespace hipode;
using namespace std::chrono_literals;

namespace {

using actors::make_policy;
using actors::PolicyError;
using actors::with_noise;

const std::atomic<bool>& g_stop = runtime::stop_requested();

// One --segment: a policy run for `steps` transitions.
struct Segment {
  std::string name, policy = "random";
  uint64_t steps = 0;
  double noise = 0;
  bool sample = false;
  std::string describe() const {
    std::ostringstream s;
    s << "policy=" << policy << ",steps=" << steps;
    if (noise > 0) s << ",noise=" << noise;
    if (sample) s << ",sample=1";
    if (!name.empty()) s << ",name=" << name;
    return s.str();
  }
};

// "policy=actor:f.ckpt,steps=40000,noise=0.3,sample=1,name=medium"
Segment parse_segment(const std::string& text) {
  Segment seg;
  bool has_steps = false;
  std::istringstream items(text);
  for (std::string item; std::getline(items, item, ',');) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos) throw PolicyError("--segment '" + text + "': '" + item + "' is not key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    try {
      size_t used = 0;
      if (key == "policy") seg.policy = value;
      else if (key == "name") seg.name = value;
      else if (key == "steps") {
        const long long v = std::stoll(value, &used);
        if (used != value.size() || v < 1) throw std::invalid_argument(value);
        seg.steps = uint64_t(v);
        has_steps = true;
      } else if (key == "noise") {
        seg.noise = std::stod(value, &used);
        if (used != value.size() || !(seg.noise >= 0) || seg.noise > 100) throw std::invalid_argument(value);
      } else if (key == "sample") {
        if (value != "0" && value != "1" && value != "true" && value != "false") throw std::invalid_argument(value);
        seg.sample = value == "1" || value == "true";
      } else {
        throw PolicyError("--segment '" + text + "': unknown key '" + key + "' (policy, steps, noise, sample, name)");
      }
    } catch (const std::logic_error&) {
      throw PolicyError("--segment '" + text + "': bad value for '" + key + "': '" + value + "'");
    }
  }
  if (!has_steps) throw PolicyError("--segment '" + text + "': steps=N is required");
  return seg;
}

// Seeds of segment k: segment 0 uses --seed as a single-policy run always did.
uint64_t segment_seed(uint64_t seed, size_t k) { return k == 0 ? seed : seed + 0x9E3779B97F4A7C15ULL * k; }

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Roll a policy in a task; write the transitions as a D4RL-format HDF5 file and/or publish them on the bus.\n"
      "Policies: 'random' (uniform actions) or 'actor:<file>' (the actor of a TD3+BC checkpoint from common/nn)."};
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  std::string task_name = "hopper", out, publish, policy_spec = "random", name;
  uint64_t steps = 10000, seed = 0;
  std::vector<int> actor_hidden{256, 256};
  float max_action = 1.0f;
  uint32_t batch = 256, wait_readers = 0, expect_readers = 0;
  double rate = 0, linger_s = 30, wait_readers_s = 30;
  bool no_infos = false, json = false, sample = false;
  double noise = 0;
  std::vector<std::string> segment_specs;
  app.add_option("--task", task_name, "hopper, halfcheetah or walker2d")
      ->check(CLI::IsMember({"hopper", "halfcheetah", "walker2d"}))
      ->capture_default_str();
  app.add_option("--steps", steps, "transitions to collect (the last episode is cut off there)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 40))
      ->capture_default_str();
  app.add_option("--seed", seed, "seed of the episode resets and of the random policy")->capture_default_str();
  auto* policy_option =
      app.add_option("--policy", policy_spec, "random, or actor:<file> (TD3+BC checkpoint or behaviour actor file)")
          ->capture_default_str();
  auto* steps_option = app.get_option("--steps");
  auto* noise_option =
      app.add_option("--noise", noise, "std of Gaussian noise added to each action (clipped to the control range)")
          ->check(CLI::Range(0.0, 100.0))
          ->capture_default_str();
  auto* sample_option =
      app.add_flag("--sample", sample, "sample the actor file's tanh-Gaussian policy instead of its deterministic action");
  app.add_option("--segment", segment_specs,
                 "repeatable: policy=<p>,steps=<n>[,noise=<std>][,sample=1][,name=<label>]; segments run one after "
                 "the other, episodes never span two (instead of --policy/--steps/--noise/--sample)")
      ->take_all()
      ->excludes(policy_option)
      ->excludes(steps_option)
      ->excludes(noise_option)
      ->excludes(sample_option);
  app.add_option("--actor-hidden", actor_hidden, "hidden layer sizes of the checkpoint's actor")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--max-action", max_action, "the checkpoint actor's action bound")->capture_default_str();
  app.add_option("--out,-o", out, "HDF5 file to write (overwritten)");
  app.add_option("--publish", publish, "also publish the transitions on this stream (e.g. real)");
  app.add_option("--name", name, "writer name on the bus (default: collect/<task>)");
  app.add_flag("--no-infos", no_infos, "do not store infos/qpos and infos/qvel");
  app.add_option("--batch", batch, "transitions per batch when publishing")->check(CLI::Range(1u, 1u << 20))
      ->capture_default_str();
  app.add_option("--wait-readers", wait_readers, "wait for this many matched readers before publishing")
      ->capture_default_str();
  app.add_option("--wait-readers-timeout", wait_readers_s, "seconds to wait for them")->capture_default_str();
  app.add_option("--expect-readers", expect_readers, "after the end record, wait until this many readers have it all")
      ->capture_default_str();
  app.add_option("--linger", linger_s, "seconds to wait for those readers")->capture_default_str();
  app.add_option("--rate", rate, "batches per second when publishing, 0 for as fast as possible")->capture_default_str();
  app.add_flag("--json", json, "print a JSON summary on stdout");
  CLI11_PARSE(app, argc, argv);
  bus_options.apply_logging();
  if (out.empty() && publish.empty()) {
    spdlog::error("nothing to do: give --out file.hdf5 and/or --publish <stream>");
    return 1;
  }
  if (name.empty()) name = "collect/" + task_name;

  try {
    auto task = tasks::Task::make(task_name);
    std::vector<Segment> segments;
    std::vector<actors::Policy> policies;
    try {
      if (segment_specs.empty()) {
        Segment seg;
        seg.policy = policy_spec;
        seg.steps = steps;
        seg.noise = noise;
        seg.sample = sample;
        segments.push_back(seg);
      } else {
        for (const std::string& spec : segment_specs) segments.push_back(parse_segment(spec));
      }
      for (size_t k = 0; k < segments.size(); ++k) {
        const Segment& seg = segments[k];
        const uint64_t sseed = segment_seed(seed, k);
        if (seg.sample && seg.policy.rfind("actor:", 0) != 0)
          throw PolicyError("sample=1 (--sample) needs an actor:<file> policy, not '" + seg.policy + "'");
        policies.push_back(with_noise(make_policy(seg.policy, *task, sseed, actor_hidden, max_action, seg.sample), *task,
                                      seg.noise, sseed ^ 0xD1B54A32D192ED03ULL));
      }
    } catch (const PolicyError& e) {
      spdlog::error("{}", e.what());
      return 1;
    }
    steps = 0;
    for (const Segment& seg : segments) steps += seg.steps;
    runtime::stop_on_signals();

    data::Dataset dataset(actors::dataset_shape(*task, !no_infos));
    tasks::Episode episode(task);
    tasks::Rng reset_seeds(seed);
    uint64_t episodes = 0;
    double return_sum = 0;
    const auto start = std::chrono::steady_clock::now();
    auto next_report = start + 2s;
    nlohmann::json segment_json = nlohmann::json::array();
    for (size_t k = 0; k < segments.size(); ++k) {
      const Segment& seg = segments[k];
      const uint64_t segment_begin = dataset.size(), segment_end = segment_begin + seg.steps;
      uint64_t segment_episodes = 0;
      double segment_return = 0, segment_min = 0, segment_max = 0;
      while (dataset.size() < segment_end) {
        if (g_stop) {
          spdlog::error("interrupted after {} of {} transitions; nothing written", dataset.size(), steps);
          return 4;
        }
        const int remaining = static_cast<int>(std::min<uint64_t>(segment_end - dataset.size(), 1u << 30));
        const actors::EpisodeStats stats =
            actors::record_episode(episode, reset_seeds.next_u64(), policies[k], dataset, remaining);
        segment_min = segment_episodes == 0 ? stats.episode_return : std::min(segment_min, stats.episode_return);
        segment_max = segment_episodes == 0 ? stats.episode_return : std::max(segment_max, stats.episode_return);
        ++episodes;
        ++segment_episodes;
        return_sum += stats.episode_return;
        segment_return += stats.episode_return;
        if (std::chrono::steady_clock::now() > next_report) {
          spdlog::info("collected {} of {} transitions ({} episodes, mean return {:.1f})", dataset.size(), steps,
                       episodes, return_sum / double(episodes));
          next_report += 2s;
        }
      }
      // An episode cut off by the segment's end: a time-out, so the next segment starts a new one.
      const size_t last = dataset.size() - 1;
      if (k + 1 < segments.size() && !dataset.terminals[last] && !dataset.timeouts[last]) dataset.timeouts[last] = 1;
      segment_json.push_back({{"spec", seg.describe()},
                              {"first_row", segment_begin},
                              {"steps", seg.steps},
                              {"episodes", segment_episodes},
                              {"mean_episode_return", segment_return / double(segment_episodes)},
                              {"min_episode_return", segment_min},
                              {"max_episode_return", segment_max}});
      if (!segment_specs.empty()) {
        const std::string key = "segments/" + std::to_string(k) + "/";
        dataset.metadata[key + "spec"] = seg.describe();
        dataset.metadata[key + "policy"] = seg.policy;
        if (!seg.name.empty()) dataset.metadata[key + "name"] = seg.name;
        dataset.metadata[key + "first_row"] = static_cast<int64_t>(segment_begin);
        dataset.metadata[key + "steps"] = static_cast<int64_t>(seg.steps);
        dataset.metadata[key + "noise"] = seg.noise;
        dataset.metadata[key + "sample"] = static_cast<int64_t>(seg.sample);
        dataset.metadata[key + "episodes_started"] = static_cast<int64_t>(segment_episodes);
        dataset.metadata[key + "mean_episode_return"] = segment_return / double(segment_episodes);
        dataset.metadata[key + "min_episode_return"] = segment_min;
        dataset.metadata[key + "max_episode_return"] = segment_max;
        spdlog::info("segment {} ({}): {} transitions, {} episodes, mean return {:.1f} (min {:.1f}, max {:.1f})", k,
                     seg.describe(), seg.steps, segment_episodes, segment_return / double(segment_episodes), segment_min,
                     segment_max);
      }
    }
    const double collect_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    spdlog::info("collected {} transitions, {} episodes (mean return {:.2f}) in {:.2f} s ({:.0f} steps/s)",
                 dataset.size(), episodes, return_sum / double(episodes), collect_seconds,
                 double(dataset.size()) / std::max(collect_seconds, 1e-9));
    std::string segments_text;
    for (const Segment& seg : segments) segments_text += (segments_text.empty() ? "" : " ; ") + seg.describe();
    if (segments.size() > 1) policy_spec = "segments";
    dataset.metadata["task"] = task->name();
    dataset.metadata["policy"] = policy_spec;
    if (segments.size() > 1 || noise > 0 || sample) dataset.metadata["segment_specs"] = segments_text;
    if (!segment_specs.empty()) dataset.metadata["segment_count"] = static_cast<int64_t>(segments.size());
    dataset.metadata["seed"] = static_cast<int64_t>(seed);
    dataset.metadata["source"] = std::string("hipode-collect");
    dataset.metadata["episodes_started"] = static_cast<int64_t>(episodes);
    dataset.metadata["mean_episode_return"] = return_sum / double(episodes);

    double write_seconds = 0;
    if (!out.empty()) {
      const auto write_start = std::chrono::steady_clock::now();
      data::write_d4rl(out, dataset);
      write_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
      spdlog::info("wrote {} rows to {} in {:.2f} s", dataset.size(), out, write_seconds);
    }

    streaming::PublishSummary summary;
    if (!publish.empty()) {
      const streaming::ShardPlan plan = streaming::plan_shard(dataset, 0, 1);
      msg::DatasetDescription description = streaming::describe_dataset(dataset, publish, 1);
      description.task = task->name();
      description.dataset = task->name() + "-" + (policy_spec == "random" || policy_spec == "segments" ? policy_spec : "actor") + "-seed" +
                            std::to_string(seed);
      description.source = "hipode-collect " + (segments.size() > 1 ? "--segment " + segments_text : "--policy " + policy_spec);
      auto participant = bus::make_participant(bus_options.config(name));
      streaming::PublishOptions options;
      options.stream = publish;
      options.writer_name = name;
      options.batch = batch;
      options.rate = rate;
      options.wait_readers = wait_readers;
      options.wait_readers_timeout = std::chrono::milliseconds(int64_t(wait_readers_s * 1000));
      options.expect_readers = expect_readers;
      options.linger = std::chrono::milliseconds(int64_t(linger_s * 1000));
      options.stop = &g_stop;
      options.on_start = [&](uint64_t transitions, uint64_t) { runtime::announce(json, "publishing", transitions); };
      summary = streaming::publish_dataset(*participant, dataset, plan, description, options);
      if (summary.aborted) spdlog::error("stream '{}' ended as aborted: {}", publish, summary.abort_reason);
      else spdlog::info("published {} transitions on stream '{}' in {:.2f} s", summary.transitions, publish, summary.seconds);
      if (expect_readers && summary.complete_readers < expect_readers && !summary.aborted)
        spdlog::error("only {} of {} readers reported the whole stream within {} s (--linger); {}",
                      summary.complete_readers, expect_readers, linger_s, summary.readers);
    }
    if (json) {
      nlohmann::json j{{"task", task->name()},
                       {"policy", policy_spec},
                       {"seed", seed},
                       {"transitions", dataset.size()},
                       {"episodes", episodes},
                       {"mean_episode_return", return_sum / double(episodes)},
                       {"collect_seconds", collect_seconds},
                       {"write_seconds", write_seconds},
                       {"out", out},
                       {"stream", publish},
                       {"published", summary.transitions},
                       {"complete_readers", summary.complete_readers},
                       {"aborted", summary.aborted},
                       {"segments", segment_json}};
      std::cout << j.dump() << std::endl;
    }
    if (summary.aborted) return 4;
    return !publish.empty() && summary.complete_readers < expect_readers ? 3 : 0;
  } catch (const data::DatasetError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
}
