// Unit tests of common/plot: each chart is drawn to a temporary PNG, read back and checked
// pixel by pixel where the drawing is known (frame border, band fills, reference line, title).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "plot/plot.hpp"
#include "support/scratch_dir.hpp"

namespace plot = hipode::plot;
namespace fs = std::filesystem;

namespace {

// BGR of the first two palette colours, of the frame border and of the reference line.
const cv::Vec3b kBlue{180, 119, 31}, kOrange{14, 127, 255}, kBorder{90, 90, 90}, kReference{70, 70, 70};

std::string temp_png(const std::string& name) {
  // One folder for the process, removed when it exits.
  static const hipode::testing::ScratchDir dir("hipode-plot-test");
  return dir.file(name + ".png");
}

// The plotting area, found from its border: the first and last rows that are mostly border
// colour, and that row's first and last border pixels (inclusive bounds).
struct Area {
  int left = -1, right = -1, top = -1, bottom = -1;
};

Area find_area(const cv::Mat& image) {
  Area a;
  for (int y = 0; y < image.rows; ++y) {
    int count = 0, first = -1, last = -1;
    for (int x = 0; x < image.cols; ++x)
      if (image.at<cv::Vec3b>(y, x) == kBorder) {
        ++count;
        if (first < 0) first = x;
        last = x;
      }
    if (count > image.cols / 2) {
      if (a.top < 0) a.top = y, a.left = first, a.right = last;
      a.bottom = y;
    }
  }
  return a;
}

// Whether `p` is white blended towards `c` by an alpha in [0.12, 0.32] (a band fill).
bool is_tint(cv::Vec3b p, cv::Vec3b c) {
  int strongest = 0;
  for (int ch = 1; ch < 3; ++ch)
    if (255 - c[ch] > 255 - c[strongest]) strongest = ch;
  const double alpha = (255.0 - p[strongest]) / (255.0 - c[strongest]);
  if (alpha < 0.12 || alpha > 0.32) return false;
  for (int ch = 0; ch < 3; ++ch)
    if (std::abs(p[ch] - (255.0 - alpha * (255.0 - c[ch]))) > 3) return false;
  return true;
}

struct ColumnTint {
  int count = 0;
  double mean_row = 0;
};

ColumnTint tint_in_column(const cv::Mat& image, int x, cv::Vec3b c, const Area& area) {
  ColumnTint t;
  for (int y = area.top + 1; y < area.bottom; ++y)
    if (is_tint(image.at<cv::Vec3b>(y, x), c)) ++t.count, t.mean_row += y;
  if (t.count) t.mean_row /= t.count;
  return t;
}

// The column of data x in a frame spanning [x0, x1] over `area` (as the charts map it).
int column_of(double x, double x0, double x1, const Area& area) {
  return area.left + int(std::lround((x - x0) / (x1 - x0) * (area.right - area.left + 1)));
}

template <typename Exception>
void expect_throw_naming(const std::function<void()>& draw, const std::string& name) {
  try {
    draw();
    ADD_FAILURE() << "no exception, expected one naming " << name;
  } catch (const Exception& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}

plot::Band flat_band(const std::string& name, double x_end, double mean, double half_width) {
  plot::Band b{name, {}, {}, {}, {}};
  for (double x = 0; x <= x_end + 1e-9; x += 1) {
    b.x.push_back(x);
    b.y.push_back(mean);
    b.low.push_back(mean - half_width);
    b.high.push_back(mean + half_width);
  }
  return b;
}

std::vector<plot::IntervalRow> three_rows() {
  return {{"hopper-medium-replay hipode", 1.0, 0.2, 2.0, 0},
          {"hopper-medium-replay real only", -0.5, -1.5, 0.4, 1},
          {"walker2d-medium hipode", 2.5, 1.0, 4.0, 0}};
}

}  // namespace

TEST(PlotBandChart, IsAPngOfTheRequestedSize) {
  const std::string path = temp_png("band-size");
  plot::ChartOptions o;
  o.title = "return over training";
  o.width = 640;
  o.height = 420;
  plot::band_chart(path, {flat_band("hipode", 10, 3, 1)}, o);
  const cv::Mat image = cv::imread(path);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 640);
  EXPECT_EQ(image.rows, 420);
}

TEST(PlotBandChart, FillsBetweenTheEdgesInTheSeriesColour) {
  // A spans x 0..10 around y 3 (2..4), B spans x 0..5 around y 7 (6..8): at x = 2.5 both
  // fills are in the column, B above A with white between; at x = 7.5 only A's.
  const std::string path = temp_png("band-fill");
  plot::ChartOptions o;
  plot::band_chart(path, {flat_band("A", 10, 3, 1), flat_band("B", 5, 7, 1)}, o);
  const cv::Mat image = cv::imread(path);
  ASSERT_FALSE(image.empty());
  const Area area = find_area(image);
  ASSERT_GT(area.top, 0);
  const int height = area.bottom - area.top;
  const int left_column = column_of(2.5, 0, 10, area), right_column = column_of(7.5, 0, 10, area);

  const ColumnTint a = tint_in_column(image, left_column, kBlue, area);
  const ColumnTint b = tint_in_column(image, left_column, kOrange, area);
  // Each band is 2 of the 6.48 units of the padded y range, less its mean line.
  EXPECT_GT(a.count, height / 5) << "A's fill at x = 2.5";
  EXPECT_LT(a.count, height * 2 / 5);
  EXPECT_GT(b.count, height / 5) << "B's fill at x = 2.5";
  EXPECT_LT(b.mean_row, a.mean_row) << "B (higher values) is drawn above A";
  const int middle = int(std::lround((a.mean_row + b.mean_row) / 2));
  EXPECT_FALSE(is_tint(image.at<cv::Vec3b>(middle, left_column), kBlue));
  EXPECT_FALSE(is_tint(image.at<cv::Vec3b>(middle, left_column), kOrange));

  EXPECT_GT(tint_in_column(image, right_column, kBlue, area).count, height / 5) << "A's fill at x = 7.5";
  EXPECT_EQ(tint_in_column(image, right_column, kOrange, area).count, 0) << "B ends at x = 5";
}

TEST(PlotBandChart, SkipsNonFinitePointsWithAGapInTheFill) {
  plot::Band band = flat_band("A", 10, 3, 1);
  band.low[5] = NAN;  // x = 5: the fill has a gap from x = 4 to x = 6
  band.y[8] = INFINITY;
  const std::string path = temp_png("band-nan");
  plot::band_chart(path, {band}, plot::ChartOptions{});
  const cv::Mat image = cv::imread(path);
  ASSERT_FALSE(image.empty());
  const Area area = find_area(image);
  const int height = area.bottom - area.top;
  // (Not at x = 2 or 8: grid lines there.) In the gap only the mean line's anti-aliased edges.
  EXPECT_GT(tint_in_column(image, column_of(2.5, 0, 10, area), kBlue, area).count, height * 4 / 5);
  EXPECT_LE(tint_in_column(image, column_of(5, 0, 10, area), kBlue, area).count, 4);
  EXPECT_GT(tint_in_column(image, column_of(8.5, 0, 10, area), kBlue, area).count, height * 4 / 5);
}

TEST(PlotBandChart, BadInputThrowsNamingTheFunction) {
  const std::string path = temp_png("band-bad");
  const plot::ChartOptions o;
  expect_throw_naming<std::invalid_argument>([&] { plot::band_chart(path, {}, o); }, "band_chart");
  plot::Band short_high = flat_band("A", 10, 3, 1);
  short_high.high.pop_back();
  expect_throw_naming<std::invalid_argument>([&] { plot::band_chart(path, {short_high}, o); }, "band_chart");
  expect_throw_naming<std::invalid_argument>([&] { plot::band_chart(path, {plot::Band{"empty", {}, {}, {}, {}}}, o); },
                                             "band_chart");
  const plot::Band all_nan{"nan", {0, 1}, {NAN, NAN}, {NAN, 0}, {1, NAN}};
  expect_throw_naming<std::invalid_argument>([&] { plot::band_chart(path, {all_nan}, o); }, "band_chart");
  const std::string unwritable = "/nonexistent-hipode-dir/band.png";
  expect_throw_naming<std::runtime_error>([&] { plot::band_chart(unwritable, {flat_band("A", 3, 1, 1)}, o); },
                                          unwritable);
}

TEST(PlotIntervalChart, IsAPngOfTheRequestedSize) {
  const std::string path = temp_png("interval-size");
  plot::IntervalChartOptions o;
  o.chart.width = 700;
  o.chart.height = 360;
  o.group_names = {"hipode", "real only"};
  plot::interval_chart(path, three_rows(), o);
  const cv::Mat image = cv::imread(path);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 700);
  EXPECT_EQ(image.rows, 360);
}

TEST(PlotIntervalChart, GrowsTallerForManyRows) {
  std::vector<plot::IntervalRow> rows;
  for (int i = 0; i < 40; ++i) rows.push_back({"row " + std::to_string(i), double(i), i - 1.0, i + 1.0});
  plot::IntervalChartOptions o;
  o.chart.height = 300;
  const std::string path = temp_png("interval-tall");
  plot::interval_chart(path, rows, o);
  const cv::Mat image = cv::imread(path);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 960);
  EXPECT_GE(image.rows, 40 * 22);
}

TEST(PlotIntervalChart, DrawsTheReferenceLineWhereTheRangePutsIt) {
  for (const double reference : {0.0, 3.2}) {
    plot::IntervalChartOptions o;
    o.reference = reference;
    const std::string path = temp_png("interval-reference");
    plot::interval_chart(path, three_rows(), o);
    const cv::Mat image = cv::imread(path);
    ASSERT_FALSE(image.empty());
    const Area area = find_area(image);
    ASSERT_GT(area.top, 0);
    // The intervals span -1.5 .. 4.0 (the reference lies inside): 5% more on each side.
    const double x0 = -1.5 - 0.275, x1 = 4.0 + 0.275;
    const int expected = column_of(reference, x0, x1, area);
    auto dashes = [&](int x) {
      int n = 0;
      for (int y = area.top + 1; y < area.bottom; ++y) n += image.at<cv::Vec3b>(y, x) == kReference;
      return n;
    };
    const int height = area.bottom - area.top;
    const int at = std::max({dashes(expected - 1), dashes(expected), dashes(expected + 1)});
    EXPECT_GT(at, height * 2 / 5) << "reference " << reference << " at column " << expected;
    for (int x = area.left + 1; x < area.right; ++x) {
      if (std::abs(x - expected) > 2) {
        EXPECT_LT(dashes(x), height / 20) << "column " << x;
      }
    }
  }
}

TEST(PlotIntervalChart, BadInputThrowsNamingTheFunction) {
  const std::string path = temp_png("interval-bad");
  const plot::IntervalChartOptions o;
  expect_throw_naming<std::invalid_argument>([&] { plot::interval_chart(path, {}, o); }, "interval_chart");
  expect_throw_naming<std::invalid_argument>([&] { plot::interval_chart(path, {{"nan", NAN, 0, 1}}, o); },
                                             "interval_chart");
  expect_throw_naming<std::invalid_argument>([&] { plot::interval_chart(path, {{"flipped", 1, 2, 0}}, o); },
                                             "flipped");
  plot::IntervalChartOptions named = o;
  named.group_names = {"only one"};
  expect_throw_naming<std::invalid_argument>([&] { plot::interval_chart(path, {{"g", 1, 0, 2, 1}}, named); },
                                             "interval_chart");
  plot::IntervalChartOptions bad_reference = o;
  bad_reference.reference = NAN;
  expect_throw_naming<std::invalid_argument>([&] { plot::interval_chart(path, three_rows(), bad_reference); },
                                             "interval_chart");
  const std::string unwritable = "/nonexistent-hipode-dir/interval.png";
  expect_throw_naming<std::runtime_error>([&] { plot::interval_chart(unwritable, three_rows(), o); }, unwritable);
}

// A dashed series is drawn in dashes along its path, a solid one without a break: across the
// middle half of the plotting area, the row of a flat dashed line holds many separate runs of its
// colour covering about 8 of every 15 pixels (and the round ends); the solid line's row one run.
TEST(PlotLineChart, ADashedSeriesIsDrawnInDashesASolidOneWhole) {
  const std::string path = temp_png("line-dashed");
  plot::ChartOptions o;
  o.width = 800;
  o.height = 500;
  plot::line_chart(path, {{"solid", {0, 10}, {1, 1}}, {"dashed", {0, 10}, {3, 3}, true}}, o);
  const cv::Mat image = cv::imread(path);
  ASSERT_FALSE(image.empty());
  const Area area = find_area(image);
  ASSERT_GT(area.top, 0);
  const int from = area.left + (area.right - area.left) / 4, to = area.left + (area.right - area.left) * 3 / 4;
  // The runs of colour `c` in its line's row (the area's row with the most pixels of it), and the
  // percentage of the columns they cover.
  const auto runs_in_row = [&](cv::Vec3b c, int& covered) {
    int best_row = -1, best = -1;
    for (int y = area.top + 1; y < area.bottom; ++y) {
      int n = 0;
      for (int x = from; x < to; ++x) n += image.at<cv::Vec3b>(y, x) == c;
      if (n > best) best = n, best_row = y;
    }
    int runs = 0;
    bool in = false;
    covered = 0;
    for (int x = from; x < to; ++x) {
      const bool on = image.at<cv::Vec3b>(best_row, x) == c;
      covered += on;
      runs += on && !in;
      in = on;
    }
    covered = covered * 100 / (to - from);
    return runs;
  };
  int covered = 0;
  EXPECT_EQ(runs_in_row(kBlue, covered), 1);
  EXPECT_GT(covered, 95);
  const int dashes = runs_in_row(kOrange, covered);
  EXPECT_GE(dashes, 15) << "about 370 pixels at 15 a dash";
  EXPECT_GT(covered, 45);
  EXPECT_LT(covered, 80);
}

// Every chart kind keeps a long title whole: nothing drawn above the plotting area touches the
// image's side edges.
TEST(PlotTitle, LongTitleIsNotCutAtTheEdges) {
  std::string title;
  while (title.size() < 200) title += "hopper-medium-replay " + std::to_string(title.size()) + " ";
  title.resize(200);
  plot::ChartOptions o;
  o.title = title;
  o.width = 600;
  o.height = 400;
  plot::IntervalChartOptions io;
  io.chart = o;
  const std::vector<std::pair<std::string, std::function<void(const std::string&)>>> charts = {
      {"line", [&](const std::string& p) { plot::line_chart(p, {{"s", {0, 1, 2}, {1, 3, 2}}}, o); }},
      {"histogram", [&](const std::string& p) { plot::histogram_chart(p, {{"s", {1, 2, 2, 3}}}, o); }},
      {"band", [&](const std::string& p) { plot::band_chart(p, {flat_band("A", 4, 1, 0.5)}, o); }},
      {"interval", [&](const std::string& p) { plot::interval_chart(p, three_rows(), io); }}};
  for (const auto& [kind, draw] : charts) {
    const std::string path = temp_png("title-" + kind);
    draw(path);
    const cv::Mat image = cv::imread(path);
    ASSERT_FALSE(image.empty()) << kind;
    EXPECT_EQ(image.cols, 600) << kind;
    const Area area = find_area(image);
    ASSERT_GT(area.top, 0) << kind;
    int leftmost = image.cols, rightmost = -1, inked = 0;
    for (int y = 0; y < area.top; ++y)
      for (int x = 0; x < image.cols; ++x) {
        const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
        if (p[0] < 200 || p[1] < 200 || p[2] < 200) {
          ++inked;
          leftmost = std::min(leftmost, x);
          rightmost = std::max(rightmost, x);
        }
      }
    EXPECT_GT(inked, 1000) << kind << ": the title is drawn";
    EXPECT_GE(leftmost, 4) << kind;
    EXPECT_LE(rightmost, image.cols - 5) << kind;
  }
}
