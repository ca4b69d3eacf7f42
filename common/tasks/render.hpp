#pragma once
// Offscreen rendering of task states to a video file, with no display: EGL surfaceless
// (Mesa llvmpipe) + MuJoCo's mjr_* renderer into its offscreen buffer + cv::VideoWriter.
// Separate library (hipode_tasks_render) so the physics library needs no GL.

#include "tasks/task.hpp"

#include <memory>
#include <string>
#include <vector>

namespace hipode::tasks {

struct RenderOptions {
  int width = 640;
  int height = 480;
  double fps = 0;               // 0: real time, 1 / task.dt()
  std::string camera = "track";  // a camera of the model; empty or unknown: free camera on the torso
  bool shadows = false;         // off: about 2x faster on llvmpipe
};

struct VideoSummary {
  std::string path;      // the file written (the extension changes to .avi on MJPG fallback)
  std::string codec;     // "avc1" or "MJPG"
  int frames = 0;
  double ms_per_frame = 0;  // render + read-back + encode
};

class VideoRecorder {
 public:
  // Opens the GL context and the video file. For ".mp4" tries avc1 (H.264) and falls back to
  // MJPG in "<stem>.avi"; any other extension is written as MJPG. Throws std::runtime_error.
  VideoRecorder(std::shared_ptr<const Task> task, const std::string& path, RenderOptions options = {});
  ~VideoRecorder();
  VideoRecorder(const VideoRecorder&) = delete;
  VideoRecorder& operator=(const VideoRecorder&) = delete;

  // Renders the state in d (an mjData of this task's model) as the next frame.
  void add_frame(const mjData* d);
  VideoSummary finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Runs one episode from reset(seed) with uniform random actions (action_seed) for at most
// max_steps steps, writing a frame per env step (and the start state).
VideoSummary render_random_episode(std::shared_ptr<const Task> task, std::uint64_t seed, std::uint64_t action_seed,
                                   int max_steps, const std::string& path, const RenderOptions& options = {});

// Renders recorded states, one frame per row: qpos (frames x nq), qvel (frames x nv), e.g. a dataset
// episode's infos/qpos and infos/qvel.
VideoSummary render_states(std::shared_ptr<const Task> task, std::span<const double> qpos,
                           std::span<const double> qvel, const std::string& path, const RenderOptions& options = {});

}  // namespace hipode::tasks
