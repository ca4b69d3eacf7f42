// Offscreen rendering: a real video file whose frames show the moving robot.
#include "tasks/render.hpp"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

namespace hipode::tasks {
namespace {

namespace fs = std::filesystem;

std::vector<cv::Mat> read_frames(const std::string& path) {
  cv::VideoCapture capture(path);
  std::vector<cv::Mat> frames;
  for (cv::Mat frame; capture.read(frame);) frames.push_back(frame.clone());
  return frames;
}

TEST(RenderTest, RandomEpisodeVideoHasOneFramePerStepAndShowsMotion) {
  const fs::path dir = fs::temp_directory_path() / ("hipode_render_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  for (TaskId id : {TaskId::kHopper, TaskId::kHalfCheetah}) {
    auto task = Task::make(id);
    SCOPED_TRACE(task->name());
    RenderOptions options;
    options.width = 320;
    options.height = 240;
    VideoSummary summary;
    try {
      summary = render_random_episode(task, 0, 1, 40, (dir / (task->name() + ".mp4")).string(), options);
    } catch (const std::runtime_error& e) {
      if (std::string(e.what()).rfind("EGL:", 0) == 0) GTEST_SKIP() << "no EGL here: " << e.what();
      throw;
    }
    EXPECT_TRUE(fs::exists(summary.path));
    EXPECT_TRUE(summary.codec == "avc1" || summary.codec == "MJPG");
    const std::vector<cv::Mat> frames = read_frames(summary.path);
    ASSERT_EQ(static_cast<int>(frames.size()), summary.frames);
    ASSERT_GE(frames.size(), 10u);
    const cv::Mat& first = frames.front();
    const cv::Mat& last = frames.back();
    EXPECT_EQ(first.cols, 320);
    EXPECT_EQ(first.rows, 240);
    cv::Scalar mean, stddev;
    cv::meanStdDev(first, mean, stddev);
    EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 15.0) << "frame looks blank";
    // The robot moved: the frames differ clearly.
    EXPECT_GT(cv::norm(first, last, cv::NORM_L1) / first.total(), 1.0);
    if (const char* png = std::getenv("HIPODE_RENDER_TEST_PNG"))
      cv::imwrite(std::string(png) + "_" + task->name() + ".png", frames[frames.size() / 2]);
  }
  fs::remove_all(dir);
}

TEST(RenderTest, RecordedStatesBecomeOneFrameEach) {
  auto task = Task::make(TaskId::kWalker2d);
  Episode episode(task);
  episode.reset(4);
  std::vector<double> qpos, qvel, action(6, 0.5);
  for (int i = 0; i < 12; ++i) {
    qpos.insert(qpos.end(), episode.qpos().begin(), episode.qpos().end());
    qvel.insert(qvel.end(), episode.qvel().begin(), episode.qvel().end());
    episode.step(std::span<const double>(action));
  }
  const fs::path file = fs::temp_directory_path() / ("hipode_render_states_" + std::to_string(::getpid()) + ".avi");
  RenderOptions options;
  options.width = 160;
  options.height = 120;
  VideoSummary summary;
  try {
    summary = render_states(task, qpos, qvel, file.string(), options);
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()).rfind("EGL:", 0) == 0) GTEST_SKIP() << "no EGL here: " << e.what();
    throw;
  }
  EXPECT_EQ(summary.codec, "MJPG");  // .avi is always MJPG
  EXPECT_EQ(summary.frames, 12);
  EXPECT_EQ(read_frames(summary.path).size(), 12u);
  fs::remove(summary.path);
  EXPECT_THROW(render_states(task, std::span(qpos).first(10), qvel, file.string(), options), std::invalid_argument);
}

}  // namespace
}  // namespace hipode::tasks
