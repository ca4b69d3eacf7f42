// hipode-render: one episode of a task rendered offscreen (EGL, no display) to a video file.
#include <hipode/tasks/render.hpp>

#include <CLI/CLI.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  CLI::App app{"Render one episode of a task (uniform random actions) to MP4 (avc1) or AVI (MJPG), offscreen."};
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
  CLI11_PARSE(app, argc, argv);
  try {
    const auto task = hipode::tasks::Task::make(task_name);
    const auto summary = hipode::tasks::render_random_episode(task, seed, seed + 1, steps, out, options);
    std::printf("%s: %d frames, codec %s, %.1f ms per frame\n", summary.path.c_str(), summary.frames,
                summary.codec.c_str(), summary.ms_per_frame);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hipode-render: %s\n", e.what());
    return 1;
  }
  return 0;
}
