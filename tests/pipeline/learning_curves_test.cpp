// The launcher's chart of every learner of a run (deploy/launcher/learning_curves.hpp): learners'
// run folders read back, and the chart drawn from known curves and read back with OpenCV (its
// size, a distinct colour per learner, real-only learners dashed, a long title kept inside the
// image). No processes, no DDS (the whole pipeline draws it: WholePipeline.* in launch_test.cpp).
#include "learning_curves.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "support/process.hpp"
#include "support/stages.hpp"

namespace hipode::launch {
namespace {

namespace fs = std::filesystem;
using hipode::testing::make_log_dir;
using hipode::testing::test_name;

// BGR of common/plot's first three palette colours (series 0, 1, 2) and of the plotting area's border.
const cv::Vec3b kBlue{180, 119, 31}, kOrange{14, 127, 255}, kGreen{44, 160, 44}, kBorder{90, 90, 90};

void write(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// Three learners that end apart: a real-only one low, two on real + synthetic higher.
std::vector<LearnerCurve> three_learners() {
  return {{"learn/td3bc-real", "td3bc", "hopper", false, 0, {0, 5000, 10000, 15000}, {5, 12, 18, 20}},
          {"learn/td3bc-hipode", "td3bc", "hopper", true, 0.1, {0, 5000, 10000, 15000}, {5, 25, 40, 52}},
          {"learn/iql-hipode", "iql", "hopper", true, 0.1, {0, 5000, 10000, 15000}, {5, 35, 60, 75}}};
}

// Pixels of exactly `c` (the lines are drawn anti-aliased: their middle keeps the colour).
int count_colour(const cv::Mat& image, cv::Vec3b c) {
  int n = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) n += image.at<cv::Vec3b>(y, x) == c;
  return n;
}

// The first row that is mostly border colour: the top of the plotting area, below the title.
int area_top(const cv::Mat& image) {
  for (int y = 0; y < image.rows; ++y) {
    int n = 0;
    for (int x = 0; x < image.cols; ++x) n += image.at<cv::Vec3b>(y, x) == kBorder;
    if (n > image.cols / 2) return y;
  }
  return -1;
}

TEST(LearningCurves, ReadsALearnersRunFolder) {
  const fs::path dir = make_log_dir(test_name());
  write(dir / "evaluations.csv",
        "step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen\n"
        "100,60.6,35.7,2.5,2.5,3000,2997\n200,104.5,0.3,3.8,3.8,3000,2997\n300,1");  // the last cut by a crash
  write(dir / "config.json",
        R"({"algo": "iql", "task": "hopper", "synthetic_streams": ["synthetic"], "synthetic_files": [],
            "synthetic_share": 0.1})");
  const std::optional<LearnerCurve> curve = read_learner_curve("learn/late", dir.string());
  ASSERT_TRUE(curve);
  EXPECT_EQ(curve->name, "learn/late");
  EXPECT_EQ(curve->steps, (std::vector<double>{100, 200}));
  EXPECT_EQ(curve->scores, (std::vector<double>{2.5, 3.8}));
  EXPECT_EQ(curve->algorithm, "iql");
  EXPECT_EQ(curve->task, "hopper");
  EXPECT_TRUE(curve->synthetic);
  EXPECT_EQ(legend_name(*curve), "learn/late (iql, real + synthetic, share 0.1)");

  write(dir / "config.json", R"({"algo": "td3bc", "synthetic_streams": [], "synthetic_files": []})");
  EXPECT_FALSE(read_learner_curve("x", dir.string())->synthetic);
  EXPECT_EQ(legend_name(*read_learner_curve("learn/a", dir.string())), "learn/a (td3bc, real only)");
  fs::remove(dir / "config.json");
  EXPECT_TRUE(read_learner_curve("x", dir.string())) << "the curve without its config";

  write(dir / "evaluations.csv", "step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen\n");
  EXPECT_FALSE(read_learner_curve("x", dir.string())) << "no evaluation yet";
  EXPECT_FALSE(read_learner_curve("x", (dir / "none").string())) << "no run folder";
}

TEST(LearningCurves, OneChartWithADistinctColourPerLearnerAndRealOnlyDashed) {
  const fs::path dir = make_log_dir(test_name());
  const std::string png = (dir / "learning_curves.png").string();
  draw_learning_curves(png, "tiny: every learner's D4RL normalized score on hopper", three_learners(), 800, 500);
  ASSERT_TRUE(fs::exists(png));
  const cv::Mat image = cv::imread(png);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 800);
  EXPECT_EQ(image.rows, 500);
  // Each learner's line in its own colour, so three colours, each drawn over a good length.
  const int blue = count_colour(image, kBlue), orange = count_colour(image, kOrange), green = count_colour(image, kGreen);
  EXPECT_GT(blue, 150);
  EXPECT_GT(orange, 300);
  EXPECT_GT(green, 300);
  // The real-only learner (the first, blue) is dashed: a third or so of its path is gaps, so it
  // has clearly fewer pixels of its colour than a solid line of its length would. Its line here
  // is the shortest on screen too, so compare along one column band: count the blue runs in
  // the row band it crosses at the middle of the x range.
  int runs = 0;
  bool in_run = false;
  const int top = area_top(image);
  ASSERT_GT(top, 0);
  for (int x = image.cols / 4; x < 3 * image.cols / 4; ++x) {
    bool any = false;
    for (int y = top; y < image.rows - 60; ++y) any |= image.at<cv::Vec3b>(y, x) == kBlue;
    if (any && !in_run) ++runs;
    in_run = any;
  }
  EXPECT_GE(runs, 10) << "a dashed line is many separate runs of its colour across the middle half";
  // The solid orange line crosses that half in one run.
  runs = 0;
  in_run = false;
  for (int x = image.cols / 4; x < 3 * image.cols / 4; ++x) {
    bool any = false;
    for (int y = top; y < image.rows - 60; ++y) any |= image.at<cv::Vec3b>(y, x) == kOrange;
    if (any && !in_run) ++runs;
    in_run = any;
  }
  EXPECT_LE(runs, 2) << "a solid line";
}

TEST(LearningCurves, ALongTitleStaysInsideTheImage) {
  const fs::path dir = make_log_dir(test_name());
  const std::string png = (dir / "long-title.png").string();
  const std::string title =
      "default-with-a-long-pipeline-name-for-every-vendor-and-shard: every learner's D4RL normalized score on "
      "hopper, halfcheetah, walker2d";
  draw_learning_curves(png, title, three_learners(), 640, 420);
  const cv::Mat image = cv::imread(png);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 640);
  const int top = area_top(image);
  ASSERT_GT(top, 0);
  // The title's ink: everything not white above the plotting area.
  int left = image.cols, right = -1, top_ink = image.rows, inked = 0;
  for (int y = 0; y < top; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      if (p[0] < 200 || p[1] < 200 || p[2] < 200) {
        ++inked;
        left = std::min(left, x), right = std::max(right, x), top_ink = std::min(top_ink, y);
      }
    }
  EXPECT_GT(inked, 1000) << "the title is drawn";
  EXPECT_GE(left, 4) << "cut at the left edge";
  EXPECT_LE(right, image.cols - 5) << "cut at the right edge";
  EXPECT_GE(top_ink, 2) << "cut at the top";
}

TEST(LearningCurves, NoCurveIsRefused) {
  EXPECT_THROW(draw_learning_curves("/tmp/none.png", "t", {}), std::invalid_argument);
}

}  // namespace
}  // namespace hipode::launch
