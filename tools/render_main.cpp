// hipode-render: one episode of a task rendered offscreen (EGL, no display) to a video file:
// a fresh episode of a policy (uniform random, or an actor file as hipode-collect reads it), or an
// episode of a D4RL-format file (from its infos/qpos, infos/qvel).
#include "data/d4rl_hdf5.hpp"
#include "actors/policies.hpp"
#include "actors/rollout.hpp"
#include "tasks/render.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  CLI::App app{"Render one episode of a task (a policy's, or one from a dataset) to MP4 (avc1) or AVI (MJPG), "
               "offscreen.\n  e.g. hipode-render --task hopper --policy "
               "actor:deploy/behaviour/hopper/actor-s00280000.ckpt -o hopper-expert.mp4"};
  std::string dataset;
  std::string policy_spec = "random";
  bool sample = false;
  std::vector<int> actor_hidden{256, 256};
  float max_action = 1.0f;
  std::size_t episode_index = 0;
  std::string task_name = "hopper";
  std::string out = "episode.mp4";
  std::uint64_t seed = 0;
  int steps = 1000;
  hipode::tasks::RenderOptions options;
  app.add_option("--task", task_name, "hopper, halfcheetah or walker2d")->capture_default_str();
  app.add_option("-o,--out", out, "Output file; .mp4 falls back to .avi (MJPG) without an H.264 encoder")
      ->capture_default_str();
  app.add_option("--seed", seed, "Reset seed (a random or sampled policy draws from seed + 1)")->capture_default_str();
  auto* policy_option =
      app.add_option("--policy", policy_spec, "random, or actor:<file> (TD3+BC checkpoint or behaviour actor file)")
          ->capture_default_str();
  app.add_flag("--sample", sample, "sample the actor file's tanh-Gaussian policy instead of its deterministic action");
  app.add_option("--actor-hidden", actor_hidden, "hidden layer sizes of the actor")->capture_default_str();
  app.add_option("--max-action", max_action, "the checkpoint actor's action bound")->capture_default_str();
  app.add_option("--steps", steps, "At most this many env steps")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--width", options.width, "Frame width")->capture_default_str()->check(CLI::Range(16, 4096));
  app.add_option("--height", options.height, "Frame height")->capture_default_str()->check(CLI::Range(16, 4096));
  app.add_option("--fps", options.fps, "Frames per second (0: real time)")->capture_default_str();
  app.add_option("--camera", options.camera, "Model camera name (empty: free tracking camera)")->capture_default_str();
  app.add_flag("--shadows", options.shadows, "Render shadows (slower)");
  app.add_option("--dataset", dataset, "D4RL-format HDF5 file with infos/qpos and infos/qvel: render its episode")
      ->check(CLI::ExistingFile)
      ->excludes(policy_option);
  app.add_option("--episode", episode_index, "Episode of --dataset (0-based, from terminals | timeouts)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    const auto task = hipode::tasks::Task::make(task_name);
    hipode::tasks::VideoSummary summary;
    if (dataset.empty() && policy_spec == "random" && !sample) {
      summary = hipode::tasks::render_random_episode(task, seed, seed + 1, steps, out, options);
    } else if (dataset.empty()) {
      // Roll the policy once, recording the state of every step, then render those states.
      const auto policy = hipode::actors::make_policy(policy_spec, *task, seed + 1, actor_hidden, max_action, sample);
      hipode::data::Dataset rows(hipode::actors::dataset_shape(*task));
      hipode::tasks::Episode episode(task);
      const auto stats = hipode::actors::record_episode(episode, seed, policy, rows, steps);
      std::printf("%s: episode of %d steps, return %.1f%s\n", policy_spec.c_str(), stats.length, stats.episode_return,
                  stats.terminated ? " (terminated)" : "");
      summary = hipode::tasks::render_states(task, rows.qpos, rows.qvel, out, options);
    } else {
      hipode::data::ReadOptions read;
      read.require_infos = true;
      const hipode::data::Dataset d = hipode::data::read_d4rl(dataset, read);
      const auto episodes = hipode::data::segment_episodes(d);
      if (episode_index >= episodes.size())
        throw std::runtime_error(dataset + " has " + std::to_string(episodes.size()) + " episodes, no episode " +
                                 std::to_string(episode_index));
      const auto& e = episodes[episode_index];
      const std::size_t rows = std::min<std::size_t>(e.size(), static_cast<std::size_t>(steps) + 1);
      const std::size_t nq = d.shape.qpos_dim, nv = d.shape.qvel_dim;
      summary = hipode::tasks::render_states(task, std::span(d.qpos).subspan(e.begin * nq, rows * nq),
                                             std::span(d.qvel).subspan(e.begin * nv, rows * nv), out, options);
    }
    std::printf("%s: %d frames, codec %s, %.1f ms per frame\n", summary.path.c_str(), summary.frames,
                summary.codec.c_str(), summary.ms_per_frame);
  } catch (const hipode::actors::PolicyError& e) {
    std::fprintf(stderr, "hipode-render: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hipode-render: %s\n", e.what());
    return 1;
  }
  return 0;
}
