// PNG charts for run folders and experiment reports (learning curves, loss curves, histograms,
// curves with confidence bands, forest plots), drawn with OpenCV so no plotting runtime is
// needed. Target hipode_plot; include "plot/plot.hpp".
//
// Every chart's title is kept whole: one line at a smaller font if that fits, else two
// balanced lines, else as many lines as it takes (the plotting area moves down).
#pragma once

#include <string>
#include <vector>

namespace hipode::plot {

// Series, bands and groups take these many colours in turn, then the colours repeat.
constexpr int kDistinctColours = 8;

// Tick values for [low, high]: about `count` round numbers (1, 2 or 5 times a power of ten).
std::vector<double> nice_ticks(double low, double high, int count);

struct Series {
  std::string name;
  std::vector<double> x;
  std::vector<double> y;
  bool dashed = false;  // a dashed line (and legend entry), e.g. the baseline among curves
};

struct ChartOptions {
  std::string title;
  std::string x_label;
  std::string y_label;
  int width = 960;
  int height = 600;  // interval_chart grows it when the rows need more room
  bool log_y = false;  // log10 axis; non-positive values are left out
};

// Lines (with point markers when a series has <= 60 points), each series in the next colour of
// the palette (solid or dashed), a legend, ticks on both axes.
// Throws std::runtime_error naming the path if the file cannot be written.
void line_chart(const std::string& path, const std::vector<Series>& series, const ChartOptions& options);

struct Sample {
  std::string name;
  std::vector<float> values;
};

// Overlaid histograms (outlines + translucent fill) of several samples on shared bins over
// their pooled 0.5%..99.5% range (values outside it are not drawn), normalized to densities
// over each whole sample so samples of different sizes compare.
void histogram_chart(const std::string& path, const std::vector<Sample>& samples, const ChartOptions& options,
                     int bins = 60);

struct Band {
  std::string name;
  std::vector<double> x, y;       // the mean curve, x ascending
  std::vector<double> low, high;  // the band around it (same length as x)
};

// Learning curves with confidence bands: each band a translucent fill between low and high in
// its series colour, the mean over it as in line_chart (line, markers when <= 60 points), a
// legend in the corner that hides the least. A point whose x or y is not finite (or y not
// positive with log_y) is left out of the line, which joins its neighbours; one whose x, low or
// high is not is left out of the fill, which has a gap there.
// Throws std::invalid_argument naming band_chart when there is no band, when a band's four
// vectors differ in length or are empty, or when a band has no drawable point;
// std::runtime_error naming the path if the file cannot be written.
void band_chart(const std::string& path, const std::vector<Band>& bands, const ChartOptions& options);

struct IntervalRow {
  std::string label;  // e.g. "hopper-medium-replay hipode"
  double estimate, low, high;
  int group = 0;  // rows of the same group share a colour (e.g. the condition)
};

struct IntervalChartOptions {
  ChartOptions chart;  // title, x_label, y_label, width, height; log_y is not used
  double reference = 0.0;  // vertical dashed line
  std::vector<std::string> group_names;  // legend entries for groups (empty: no legend)
};

// A forest plot: one row per item, top to bottom in the given order, its label on the left, a
// dot at the estimate on a horizontal interval [low, high], a vertical dashed line at the
// reference. The x axis spans the lowest and highest of the lows, highs, estimates and the
// reference, widened by 5% of that span on each side (by 0.05 when the span is 0). The image is
// made taller than chart.height when the rows need at least 22 pixels each; the legend, when
// there are group names, sits in a strip above the first row.
// Throws std::invalid_argument naming interval_chart when there is no row, a value or the
// reference is not finite, low > high, or a group is negative or has no entry in a non-empty
// group_names; std::runtime_error naming the path if the file cannot be written.
void interval_chart(const std::string& path, const std::vector<IntervalRow>& rows,
                    const IntervalChartOptions& options);

}  // namespace hipode::plot
