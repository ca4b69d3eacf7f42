#include "plot/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace hipode::plot {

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

const cv::Scalar kPalette[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214},
                               {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {127, 127, 127}};
cv::Scalar colour(size_t i) { return kPalette[i % (sizeof(kPalette) / sizeof(kPalette[0]))]; }

std::string format_tick(double v, double step) {
  char buf[32];
  if (std::abs(v) < step * 1e-6) v = 0;
  // Round thousands and millions (steps, transitions) read as 50k, 1.5M; one style per axis.
  if (step >= 1e5 && std::fmod(step, 1e5) == 0) {
    std::snprintf(buf, sizeof buf, "%gM", v / 1e6);
    return v == 0 ? "0" : buf;
  }
  if (step >= 1e3 && std::fmod(step, 1e3) == 0 && std::abs(v) < 1e9) {
    std::snprintf(buf, sizeof buf, "%gk", v / 1e3);
    return v == 0 ? "0" : buf;
  }
  if (std::abs(v) >= 1e5 || (std::abs(v) < 1e-3 && v != 0))
    std::snprintf(buf, sizeof buf, "%.1e", v);
  else if (step >= 1)
    std::snprintf(buf, sizeof buf, "%.0f", v);
  else
    std::snprintf(buf, sizeof buf, "%.*f", std::min(6, int(std::ceil(-std::log10(step)))), v);
  return buf;
}

struct Frame {
  cv::Mat image;
  cv::Rect area;  // plotting area
  double x0, x1, y0, y1;
  int px(double x) const { return area.x + int(std::lround((x - x0) / (x1 - x0) * area.width)); }
  int py(double y) const { return area.y + area.height - int(std::lround((y - y0) / (y1 - y0) * area.height)); }
};

void put(cv::Mat& img, const std::string& text, cv::Point at, double scale = 0.45, int align = 0,
         cv::Scalar c = {40, 40, 40}) {
  int base = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base);
  if (align == 1) at.x -= size.width / 2;
  if (align == 2) at.x -= size.width;
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

Frame make_frame(const ChartOptions& o, double x0, double x1, double y0, double y1, bool log_y) {
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) {
    y0 -= 0.5;
    y1 += 0.5;
  }
  const double pad = 0.04 * (y1 - y0);
  y0 -= pad;
  y1 += pad;
  Frame f{cv::Mat(o.height, o.width, CV_8UC3, cv::Scalar(255, 255, 255)),
          cv::Rect(100, 50, o.width - 130, o.height - 110), x0, x1, y0, y1};
  cv::rectangle(f.image, f.area, {90, 90, 90}, 1);
  const std::vector<double> xt = nice_ticks(x0, x1, 8), yt = nice_ticks(y0, y1, 6);
  const double xs = xt.size() > 1 ? xt[1] - xt[0] : 1, ys = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (double x : xt) {
    const int X = f.px(x);
    cv::line(f.image, {X, f.area.y}, {X, f.area.y + f.area.height}, {235, 235, 235}, 1);
    put(f.image, format_tick(x, xs), {X, f.area.y + f.area.height + 18}, 0.42, 1);
  }
  for (double y : yt) {
    const int Y = f.py(y);
    cv::line(f.image, {f.area.x, Y}, {f.area.x + f.area.width, Y}, {235, 235, 235}, 1);
    put(f.image, log_y ? format_tick(std::pow(10.0, y), std::pow(10.0, y) / 10) : format_tick(y, ys),
        {f.area.x - 6, Y + 4}, 0.42, 2);
  }
  cv::rectangle(f.image, f.area, {90, 90, 90}, 1);
  put(f.image, o.title, {o.width / 2, 30}, 0.6, 1, {0, 0, 0});
  put(f.image, o.x_label, {f.area.x + f.area.width / 2, o.height - 18}, 0.5, 1);
  // y label, rotated: drawn on a strip and rotated into place.
  if (!o.y_label.empty()) {
    cv::Mat strip(24, f.area.height, CV_8UC3, cv::Scalar(255, 255, 255));
    put(strip, o.y_label, {f.area.height / 2, 17}, 0.5, 1);
    cv::Mat rotated;
    cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    rotated.copyTo(f.image(cv::Rect(4, f.area.y, 24, f.area.height)));
  }
  return f;
}

// The legend goes in the corner of the plotting area that hides the fewest of `points` (the
// drawn data, in pixels), top right when several tie.
void legend(Frame& f, const std::vector<std::string>& names, const std::vector<cv::Point>& points = {}) {
  int widest = 0, base = 0;
  for (const auto& n : names)
    widest = std::max(widest, cv::getTextSize(n, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base).width);
  const int box_w = widest + 46, box_h = int(names.size()) * 20 + 6;
  const int left = f.area.x + 8, right = f.area.x + f.area.width - box_w - 2, top = f.area.y + 2,
            bottom = f.area.y + f.area.height - box_h - 2;
  cv::Rect box(right, top, box_w, box_h);
  size_t fewest = SIZE_MAX;
  for (const cv::Point corner : {cv::Point(right, top), cv::Point(left, top), cv::Point(right, bottom),
                                 cv::Point(left, bottom)}) {
    const cv::Rect candidate(corner.x, corner.y, box_w, box_h);
    const auto hidden = size_t(std::count_if(points.begin(), points.end(), [&](const cv::Point& p) {
      return candidate.contains(p);
    }));
    if (hidden < fewest) fewest = hidden, box = candidate;
  }
  const int x = box.x + 6;
  int y = box.y + 16;
  if (!names.empty()) cv::rectangle(f.image, box, {255, 255, 255}, cv::FILLED);
  for (size_t i = 0; i < names.size(); ++i, y += 20) {
    cv::line(f.image, {x, y - 4}, {x + 24, y - 4}, colour(i), 2, cv::LINE_AA);
    put(f.image, names[i], {x + 30, y}, 0.45);
  }
}

void write(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    throw std::runtime_error("cannot write " + path + ": " + e.what());
  }
  if (!ok) throw std::runtime_error("cannot write " + path + " (does its folder exist?)");
}

}  // namespace

void line_chart(const std::string& path, const std::vector<Series>& series, const ChartOptions& options) {
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  auto ty = [&](double y) { return options.log_y ? (y > 0 ? std::log10(y) : NAN) : y; };
  for (const auto& s : series)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      const double y = ty(s.y[i]);
      if (!std::isfinite(s.x[i]) || !std::isfinite(y)) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
    }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  Frame f = make_frame(options, x0, x1, y0, y1, options.log_y);
  std::vector<std::string> names;
  std::vector<cv::Point> drawn;  // every pixel of every line, for the legend's placement
  for (size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    names.push_back(s.name);
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      const double y = ty(s.y[i]);
      if (std::isfinite(s.x[i]) && std::isfinite(y)) pts.push_back({f.px(s.x[i]), f.py(y)});
    }
    if (pts.size() > 1) cv::polylines(f.image, pts, false, colour(k), 2, cv::LINE_AA);
    if (pts.size() <= 60)
      for (const auto& p : pts) cv::circle(f.image, p, 3, colour(k), cv::FILLED, cv::LINE_AA);
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      cv::LineIterator it(f.image, pts[i], pts[i + 1]);
      for (int j = 0; j < it.count; ++j, ++it) drawn.push_back(it.pos());
    }
    if (pts.size() == 1) drawn.push_back(pts[0]);
  }
  legend(f, names, drawn);
  write(path, f.image);
}

void histogram_chart(const std::string& path, const std::vector<Sample>& samples, const ChartOptions& options,
                     int bins) {
  std::vector<float> pooled;
  for (const auto& s : samples)
    for (float v : s.values)
      if (std::isfinite(v)) pooled.push_back(v);
  double lo = 0, hi = 1;
  if (!pooled.empty()) {
    std::sort(pooled.begin(), pooled.end());
    lo = pooled[size_t(0.005 * (pooled.size() - 1))];
    hi = pooled[size_t(0.995 * (pooled.size() - 1))];
    if (!(hi > lo)) hi = lo + 1;
  }
  const double width = (hi - lo) / bins;
  std::vector<std::vector<double>> density(samples.size(), std::vector<double>(bins, 0.0));
  double top = 0;
  for (size_t k = 0; k < samples.size(); ++k) {
    size_t n = 0;
    for (float v : samples[k].values)
      if (std::isfinite(v)) {
        ++n;  // values outside the shared range count in n but are not drawn (no pile-up at the edges)
        if (v < lo || v > hi) continue;
        density[k][std::min(int((v - lo) / width), bins - 1)] += 1;
      }
    for (double& d : density[k]) {
      d = n ? d / (n * width) : 0;
      top = std::max(top, d);
    }
  }
  ChartOptions o = options;
  if (o.y_label.empty()) o.y_label = "density";
  // Headroom above the highest bar for the legend, which sits top right.
  const double headroom = 1.1 + 0.07 * double(samples.size());
  Frame f = make_frame(o, lo, hi, 0, top > 0 ? headroom * top : 1, false);
  std::vector<std::string> names;
  for (size_t k = 0; k < samples.size(); ++k) {
    names.push_back(samples[k].name + " (n=" + std::to_string(samples[k].values.size()) + ")");
    cv::Mat layer = f.image.clone();
    std::vector<cv::Point> outline{{f.px(lo), f.py(0)}};
    for (int b = 0; b < bins; ++b) {
      const int xa = f.px(lo + b * width), xb = f.px(lo + (b + 1) * width), y = f.py(density[k][b]);
      cv::rectangle(layer, cv::Point(xa, y), cv::Point(xb, f.py(0)), colour(k), cv::FILLED);
      outline.push_back({xa, y});
      outline.push_back({xb, y});
    }
    outline.push_back({f.px(hi), f.py(0)});
    cv::addWeighted(layer, 0.25, f.image, 0.75, 0, f.image);
    cv::polylines(f.image, outline, false, colour(k), 2, cv::LINE_AA);
  }
  legend(f, names);
  write(path, f.image);
}

}  // namespace hipode::plot
