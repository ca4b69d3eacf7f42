// hipode-render: one episode of a task rendered offscreen (EGL, no display) to a video file:
// a fresh random-policy episode, or an episode of a D4RL-format file (from its infos/qpos, infos/qvel).
#include <hipode/data/d4rl_hdf5.hpp>
#include <hipode/tasks/render.hpp>

#include <CLI/CLI.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  CLI::App app{"Render one episode of a task (uniform random actions, or from a dataset) to MP4 (avc1) or AVI "
               "(MJPG), offscreen."};
  std::string dataset;
  std::size_t episode_index = 0;
  std::string task_name = "hopper";
  std::string out = "episode.mp4";
  std::uint64_t seed = 0;
  int steps = 1000;
  hipode::tasks::RenderOptions options;
  app.add_option("--task", task_name, "hopper, halfcheetah or walker2d")->capture_default_str();
  app.add_option("-o,--out", out, "Output file; .mp4 falls back to .avi (MJPG) without an H.264 encoder")
      ->capture_default_str();
  app.add_option("--seed", seed, "Reset seed (actions use seed + 1)")->capture_default_str();
  app.add_option("--steps", steps, "At most this many env steps")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--width", options.width, "Frame width")->capture_default_str()->check(CLI::Range(16, 4096));
  app.add_option("--height", options.height, "Frame height")->capture_default_str()->check(CLI::Range(16, 4096));
  app.add_option("--fps", options.fps, "Frames per second (0: real time)")->capture_default_str();
  app.add_option("--camera", options.camera, "Model camera name (empty: free tracking camera)")->capture_default_str();
  app.add_flag("--shadows", options.shadows, "Render shadows (slower)");
  app.add_option("--dataset", dataset, "D4RL-format HDF5 file with infos/qpos and infos/qvel: render its episode")
      ->check(CLI::ExistingFile);
  app.add_option("--episode", episode_index, "Episode of --dataset (0-based, from terminals | timeouts)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    const auto task = hipode::tasks::Task::make(task_name);
    hipode::tasks::VideoSummary summary;
    if (dataset.empty()) {
      summary = hipode::tasks::render_random_episode(task, seed, seed + 1, steps, out, options);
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
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hipode-render: %s\n", e.what());
    return 1;
  }
  return 0;
}
