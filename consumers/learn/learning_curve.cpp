#include "learn/learning_curve.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace hipode::learn {

std::vector<double> nice_ticks(double low, double high, int count) {
  if (!(high > low)) high = low + 1;
  const double raw = (high - low) / std::max(count, 1);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * magnitude >= raw) {
      step = m * magnitude;
      break;
    }
  std::vector<double> ticks;
  const double first = std::ceil(low / step - 1e-9);
  for (int i = 0; (first + i) * step <= high + step * 1e-9; ++i) ticks.push_back((first + i) * step);
  return ticks;
}

namespace {

std::string tick_label(double v, double spacing) {
  if (std::abs(v) < spacing * 1e-6) v = 0;
  if (std::abs(v) >= 1e4 && std::fmod(v, 1000.0) == 0) return fmt::format("{:g}k", v / 1000);
  if (spacing >= 1) return fmt::format("{:.0f}", v);
  return fmt::format("{:g}", v);
}

}  // namespace

void draw_learning_curve(const std::string& path, const std::string& title, const std::vector<CurvePoint>& points,
                         int width, int height) {
  const cv::Scalar white(255, 255, 255), black(0, 0, 0), grid(225, 225, 225), line(180, 90, 20), marker(30, 30, 200);
  cv::Mat image(height, width, CV_8UC3, white);
  const int left = 80, right = 30, top = 50, bottom = 70;
  const cv::Rect plot(left, top, width - left - right, height - top - bottom);

  double x_high = 1, y_low = 0, y_high = 100;  // the score's natural range: random 0, expert 100
  for (const auto& p : points) {
    x_high = std::max(x_high, p.step);
    if (std::isfinite(p.score)) {
      y_low = std::min(y_low, p.score);
      y_high = std::max(y_high, p.score);
    }
  }
  const auto x_ticks = nice_ticks(0, x_high, 6), y_ticks = nice_ticks(y_low, y_high, 6);
  const double x_max = std::max(x_high, x_ticks.back()), y_min = std::min(y_low, y_ticks.front()),
               y_max = std::max(y_high, y_ticks.back());
  auto to_pixel = [&](double x, double y) {
    return cv::Point(plot.x + int(std::lround(x / x_max * plot.width)),
                     plot.y + plot.height - int(std::lround((y - y_min) / (y_max - y_min) * plot.height)));
  };

  const int font = cv::FONT_HERSHEY_SIMPLEX;
  auto text = [&](const std::string& s, cv::Point at, double scale, bool center_x, bool right_align) {
    int baseline = 0;
    const cv::Size size = cv::getTextSize(s, font, scale, 1, &baseline);
    if (center_x) at.x -= size.width / 2;
    if (right_align) at.x -= size.width;
    cv::putText(image, s, at, font, scale, black, 1, cv::LINE_AA);
  };
  const double x_spacing = x_ticks.size() > 1 ? x_ticks[1] - x_ticks[0] : 1;
  const double y_spacing = y_ticks.size() > 1 ? y_ticks[1] - y_ticks[0] : 1;
  for (double t : x_ticks) {
    const cv::Point p = to_pixel(t, y_min);
    cv::line(image, {p.x, plot.y}, {p.x, plot.y + plot.height}, grid, 1);
    cv::line(image, p, {p.x, p.y + 6}, black, 1);
    text(tick_label(t, x_spacing), {p.x, p.y + 24}, 0.45, true, false);
  }
  for (double t : y_ticks) {
    const cv::Point p = to_pixel(0, t);
    cv::line(image, {plot.x, p.y}, {plot.x + plot.width, p.y}, grid, 1);
    cv::line(image, {p.x - 6, p.y}, p, black, 1);
    text(tick_label(t, y_spacing), {p.x - 10, p.y + 5}, 0.45, false, true);
  }
  cv::rectangle(image, plot, black, 1);
  text("gradient step", {plot.x + plot.width / 2, height - 20}, 0.55, true, false);
  // Vertical y label: drawn horizontally on its own image, then rotated.
  {
    const std::string label = "D4RL normalized score";
    int baseline = 0;
    const cv::Size size = cv::getTextSize(label, font, 0.55, 1, &baseline);
    cv::Mat strip(size.height + baseline + 4, size.width + 4, CV_8UC3, white);
    cv::putText(strip, label, {2, size.height + 1}, font, 0.55, black, 1, cv::LINE_AA);
    cv::Mat rotated;
    cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int x = 8, y = plot.y + (plot.height - rotated.rows) / 2;
    if (y >= 0 && y + rotated.rows <= height) rotated.copyTo(image(cv::Rect(x, y, rotated.cols, rotated.rows)));
  }
  text(title, {width / 2, 30}, 0.6, true, false);

  std::vector<cv::Point> polyline;
  for (const auto& p : points)
    if (std::isfinite(p.score)) polyline.push_back(to_pixel(p.step, p.score));
  if (polyline.size() > 1) cv::polylines(image, polyline, false, line, 2, cv::LINE_AA);
  for (const auto& p : polyline) cv::circle(image, p, 4, marker, cv::FILLED, cv::LINE_AA);

  if (!cv::imwrite(path, image)) throw std::runtime_error("cannot write " + path);
}

}  // namespace hipode::learn
