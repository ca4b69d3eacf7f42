// Offscreen rendering: a real video file whose frames show the moving robot.
#include <hipode/tasks/render.hpp>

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

}  // namespace
}  // namespace hipode::tasks
