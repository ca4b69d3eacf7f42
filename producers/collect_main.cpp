// hipode-collect: rolls a policy in a task and writes the transitions as a D4RL-format HDF5
// file and/or publishes them on the bus. Deterministic by --seed: episode i starts from
// reset seed number i of a generator seeded by --seed, the random policy draws from its own
// generator seeded by --seed.
// Policies:
//   random          uniform actions in the control range (D4RL's "random" behaviour)
//   actor:<file>    the deterministic actor of a TD3+BC checkpoint (common/nn records
//                   "actor.values" and "normalizer"; --actor-hidden must match its layers)
// A new policy kind is one more branch in make_policy() returning a data::Policy.
// Exit code: 0 done, 1 bad arguments or checkpoint, 2 other error, 3 readers did not report the
// whole stream, 4 interrupted.
#include <spdlog/spdlog.h>

#include <csignal>
#include <iostream>

#include <nlohmann/json.hpp>

#include <hipode/data/d4rl_hdf5.hpp>
#include <hipode/data/rollout.hpp>

#include "bus/cli.hpp"
#include "nn/checkpoint.hpp"
#include "nn/learners/replay.hpp"
#include "nn/models.hpp"
#include "runtime/process_setup.hpp"
#include "streaming/dataset_stream.hpp"

using namespace hipode;
using namespace std::chrono_literals;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop = true; }

// A bad --policy value or checkpoint: exit 1 with this message.
struct PolicyError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The actor of a TD3+BC checkpoint acting on raw observations (normalized as in training).
data::Policy load_actor_policy(const std::string& path, const tasks::Task& task, const std::vector<int>& hidden,
                               float max_action) {
  struct Actor {
    nn::ParamLayout layout;
    nn::DeterministicActor actor;
    nn::Parameters params;
    nn::StateNormalizer normalizer;
    nn::ActorWorkspace workspace;
    nn::Matrix obs;
  };
  auto a = std::make_shared<Actor>();
  a->actor = nn::DeterministicActor(task.observation_dim(), task.action_dim(), hidden, max_action, a->layout);
  a->params = nn::Parameters(a->layout, false);
  a->normalizer = nn::StateNormalizer::identity(task.observation_dim());
  try {
    nn::CheckpointReader reader(path);
    reader.read_parameters("actor", a->params);
    a->normalizer.load(reader, "normalizer");
  } catch (const nn::CheckpointError& e) {
    throw PolicyError(std::string(e.what()) + " (is it a TD3+BC checkpoint of task '" + task.name() +
                      "'? --actor-hidden must list its hidden layer sizes)");
  }
  a->obs.resize(task.observation_dim(), 1);
  return [a](std::span<const double> observation, std::span<double> action) {
    for (size_t i = 0; i < observation.size(); ++i) a->obs(static_cast<Eigen::Index>(i), 0) = float(observation[i]);
    a->normalizer.apply(a->obs);
    const nn::Matrix& out = a->actor.forward(a->params, a->workspace, a->obs);
    for (size_t i = 0; i < action.size(); ++i) action[i] = out(static_cast<Eigen::Index>(i), 0);
  };
}

data::Policy make_policy(const std::string& spec, const tasks::Task& task, uint64_t seed,
                         const std::vector<int>& actor_hidden, float max_action) {
  if (spec == "random") return data::uniform_random_policy(task, seed ^ 0x5DEECE66DULL);
  if (spec.rfind("actor:", 0) == 0 && spec.size() > 6)
    return load_actor_policy(spec.substr(6), task, actor_hidden, max_action);
  throw PolicyError("unknown --policy '" + spec + "': use 'random' or 'actor:<TD3+BC checkpoint file>'");
}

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
  bool no_infos = false, json = false;
  app.add_option("--task", task_name, "hopper, halfcheetah or walker2d")
      ->check(CLI::IsMember({"hopper", "halfcheetah", "walker2d"}))
      ->capture_default_str();
  app.add_option("--steps", steps, "transitions to collect (the last episode is cut off there)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 40))
      ->capture_default_str();
  app.add_option("--seed", seed, "seed of the episode resets and of the random policy")->capture_default_str();
  app.add_option("--policy", policy_spec, "random, or actor:<file> (TD3+BC checkpoint)")->capture_default_str();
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
    data::Policy policy;
    try {
      policy = make_policy(policy_spec, *task, seed, actor_hidden, max_action);
    } catch (const PolicyError& e) {
      spdlog::error("{}", e.what());
      return 1;
    }
    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);

    data::Dataset dataset(data::dataset_shape(*task, !no_infos));
    tasks::Episode episode(task);
    tasks::Rng reset_seeds(seed);
    uint64_t episodes = 0;
    double return_sum = 0;
    const auto start = std::chrono::steady_clock::now();
    auto next_report = start + 2s;
    while (dataset.size() < steps) {
      if (g_stop) {
        spdlog::error("interrupted after {} of {} transitions; nothing written", dataset.size(), steps);
        return 4;
      }
      const int remaining = static_cast<int>(std::min<uint64_t>(steps - dataset.size(), 1u << 30));
      const data::EpisodeStats stats = data::record_episode(episode, reset_seeds.next_u64(), policy, dataset, remaining);
      ++episodes;
      return_sum += stats.episode_return;
      if (std::chrono::steady_clock::now() > next_report) {
        spdlog::info("collected {} of {} transitions ({} episodes, mean return {:.1f})", dataset.size(), steps,
                     episodes, return_sum / double(episodes));
        next_report += 2s;
      }
    }
    const double collect_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    spdlog::info("collected {} transitions, {} episodes (mean return {:.2f}) in {:.2f} s ({:.0f} steps/s)",
                 dataset.size(), episodes, return_sum / double(episodes), collect_seconds,
                 double(dataset.size()) / std::max(collect_seconds, 1e-9));
    dataset.metadata["task"] = task->name();
    dataset.metadata["policy"] = policy_spec;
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
      description.dataset = task->name() + "-" + (policy_spec == "random" ? "random" : "actor") + "-seed" +
                            std::to_string(seed);
      description.source = "hipode-collect --policy " + policy_spec;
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
      options.on_start = [&](uint64_t transitions, uint64_t) { std::cout << "publishing " << transitions << std::endl; };
      summary = streaming::publish_dataset(*participant, dataset, plan, description, options);
      if (summary.aborted) spdlog::error("stream '{}' ended as aborted: {}", publish, summary.abort_reason);
      else spdlog::info("published {} transitions on stream '{}' in {:.2f} s", summary.transitions, publish, summary.seconds);
      if (expect_readers && summary.complete_readers < expect_readers && !summary.aborted)
        spdlog::error("only {} of {} readers reported the whole stream within {} s (--linger)",
                      summary.complete_readers, expect_readers, linger_s);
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
                       {"aborted", summary.aborted}};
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
