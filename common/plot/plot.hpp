// PNG charts for run folders (learning curves, loss curves, histograms), drawn with
// OpenCV so no plotting runtime is needed. Target hipode_plot; include "plot/plot.hpp".
#pragma once

#include <string>
#include <vector>

namespace hipode::plot {

// Tick values for [low, high]: about `count` round numbers (1, 2 or 5 times a power of ten).
std::vector<double> nice_ticks(double low, double high, int count);

struct Series {
  std::string name;
  std::vector<double> x;
  std::vector<double> y;
};

struct ChartOptions {
  std::string title;
  std::string x_label;
  std::string y_label;
  int width = 960;
  int height = 600;
  bool log_y = false;  // log10 axis; non-positive values are left out
};

// Lines (with point markers when a series has <= 60 points), a legend, ticks on both axes.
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

}  // namespace hipode::plot
