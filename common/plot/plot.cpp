#include "plot/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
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
static_assert(sizeof(kPalette) / sizeof(kPalette[0]) == kDistinctColours);
cv::Scalar colour(size_t i) { return kPalette[i % kDistinctColours]; }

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

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kWhite{255, 255, 255};
const cv::Scalar kBorder{90, 90, 90};
constexpr int kRightMargin = 30, kBottomMargin = 60, kTopMargin = 50, kTitleSideMargin = 12;

struct Frame {
  cv::Mat image;
  cv::Rect area;  // plotting area
  double x0, x1, y0, y1;
  int px(double x) const { return area.x + int(std::lround((x - x0) / (x1 - x0) * area.width)); }
  int py(double y) const { return area.y + area.height - int(std::lround((y - y0) / (y1 - y0) * area.height)); }
};

int text_width(const std::string& text, double scale) {
  int base = 0;
  return cv::getTextSize(text, kFont, scale, 1, &base).width;
}

void put(cv::Mat& img, const std::string& text, cv::Point at, double scale = 0.45, int align = 0,
         cv::Scalar c = {40, 40, 40}) {
  const int width = text_width(text, scale);
  if (align == 1) at.x -= width / 2;
  if (align == 2) at.x -= width;
  cv::putText(img, text, at, kFont, scale, c, 1, cv::LINE_AA);
}

// The title's lines, font scale and baselines, and where the plotting area may start below it.
struct TitleLayout {
  std::vector<std::string> lines;
  double scale = 0.6;
  std::vector<int> baselines;
  int bottom = kTopMargin;
};

// Greedy word wrap to `avail` pixels; a word wider than that on its own is split.
std::vector<std::string> wrap_words(const std::string& text, double scale, int avail) {
  std::vector<std::string> lines;
  std::string line, word;
  std::istringstream words(text);
  while (words >> word) {
    while (word.size() > 1 && text_width(word, scale) > avail) {
      size_t n = word.size() - 1;
      while (n > 1 && text_width(word.substr(0, n), scale) > avail) --n;
      if (!line.empty()) lines.push_back(line), line.clear();
      lines.push_back(word.substr(0, n));
      word = word.substr(n);
    }
    const std::string joined = line.empty() ? word : line + " " + word;
    if (text_width(joined, scale) <= avail) {
      line = joined;
    } else {
      lines.push_back(line);
      line = word;
    }
  }
  if (!line.empty()) lines.push_back(line);
  return lines;
}

TitleLayout finish_title(std::vector<std::string> lines, double scale) {
  TitleLayout t;
  t.lines = std::move(lines);
  t.scale = scale;
  int descent = 0;
  const int ascent = cv::getTextSize("Ag", kFont, scale, 1, &descent).height;
  const int pitch = ascent + descent + 4, n = int(t.lines.size());
  const int block = ascent + (n - 1) * pitch;
  // Centred in the usual top margin when it fits there, else from the top, pushing the area down.
  int first = (kTopMargin - block) / 2 + ascent;
  if (first + (n - 1) * pitch + descent + 6 > kTopMargin) first = 8 + ascent;
  for (int i = 0; i < n; ++i) t.baselines.push_back(first + i * pitch);
  t.bottom = std::max(kTopMargin, first + (n - 1) * pitch + descent + 10);
  return t;
}

// One line at a slightly smaller font if that fits, else two balanced lines, else as many as
// needed: the title is never cut at the image's edges.
TitleLayout layout_title(const std::string& title, int width) {
  if (title.empty()) return {};
  const int avail = std::max(1, width - 2 * kTitleSideMargin);
  for (double scale : {0.6, 0.55, 0.5})
    if (text_width(title, scale) <= avail) return finish_title({title}, scale);
  for (double scale : {0.5, 0.45, 0.4}) {
    int best = INT32_MAX;
    size_t split = std::string::npos;
    for (size_t i = title.find(' '); i != std::string::npos; i = title.find(' ', i + 1)) {
      const int widest = std::max(text_width(title.substr(0, i), scale), text_width(title.substr(i + 1), scale));
      if (widest < best) best = widest, split = i;
    }
    if (split != std::string::npos && best <= avail)
      return finish_title({title.substr(0, split), title.substr(split + 1)}, scale);
  }
  return finish_title(wrap_words(title, 0.4, avail), 0.4);
}

// A white image with the title drawn and the plotting area placed (left edge `left`, below the
// title); the image is at least options.height tall, taller if the area would be shorter than
// `min_area_height`. The range is [0, 1] on both axes until the caller sets it.
Frame start_frame(const ChartOptions& o, int left, int min_area_height = 0) {
  const TitleLayout t = layout_title(o.title, o.width);
  const int height = std::max(o.height, t.bottom + min_area_height + kBottomMargin);
  Frame f{cv::Mat(height, o.width, CV_8UC3, kWhite),
          cv::Rect(left, t.bottom, o.width - left - kRightMargin, height - t.bottom - kBottomMargin), 0, 1, 0, 1};
  for (size_t i = 0; i < t.lines.size(); ++i)
    put(f.image, t.lines[i], {o.width / 2, t.baselines[i]}, t.scale, 1, {0, 0, 0});
  return f;
}

// Vertical grid lines and tick labels on the x axis, the axis label below them.
void draw_x_axis(Frame& f, const std::string& label) {
  const std::vector<double> xt = nice_ticks(f.x0, f.x1, 8);
  const double xs = xt.size() > 1 ? xt[1] - xt[0] : 1;
  for (double x : xt) {
    const int X = f.px(x);
    cv::line(f.image, {X, f.area.y}, {X, f.area.y + f.area.height}, {235, 235, 235}, 1);
    put(f.image, format_tick(x, xs), {X, f.area.y + f.area.height + 18}, 0.42, 1);
  }
  put(f.image, label, {f.area.x + f.area.width / 2, f.image.rows - 18}, 0.5, 1);
}

// The y axis label, rotated: drawn on a strip and rotated into place at the left edge.
void draw_y_label(Frame& f, const std::string& label) {
  if (label.empty()) return;
  cv::Mat strip(24, f.area.height, CV_8UC3, kWhite);
  put(strip, label, {f.area.height / 2, 17}, 0.5, 1);
  cv::Mat rotated;
  cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  rotated.copyTo(f.image(cv::Rect(4, f.area.y, 24, f.area.height)));
}

// The frame of an x-y chart over the data range (y padded by 4%): grid, ticks, labels, title.
Frame make_frame(const ChartOptions& o, double x0, double x1, double y0, double y1, bool log_y) {
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) {
    y0 -= 0.5;
    y1 += 0.5;
  }
  const double pad = 0.04 * (y1 - y0);
  Frame f = start_frame(o, 100);
  f.x0 = x0, f.x1 = x1, f.y0 = y0 - pad, f.y1 = y1 + pad;
  draw_x_axis(f, o.x_label);
  const std::vector<double> yt = nice_ticks(f.y0, f.y1, 6);
  const double ys = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (double y : yt) {
    const int Y = f.py(y);
    cv::line(f.image, {f.area.x, Y}, {f.area.x + f.area.width, Y}, {235, 235, 235}, 1);
    put(f.image, log_y ? format_tick(std::pow(10.0, y), std::pow(10.0, y) / 10) : format_tick(y, ys),
        {f.area.x - 6, Y + 4}, 0.42, 2);
  }
  cv::rectangle(f.image, f.area, kBorder, 1);
  draw_y_label(f, o.y_label);
  return f;
}

// The finite extent of the drawn data.
struct Bounds {
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  void add(double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  }
  Frame frame(const ChartOptions& o) const {
    return std::isfinite(x0) ? make_frame(o, x0, x1, y0, y1, o.log_y) : make_frame(o, 0, 1, 0, 1, o.log_y);
  }
};

// A value as plotted on the y axis: log10 with log_y (NaN, so left out, if not positive).
double axis_y(const ChartOptions& o, double y) { return o.log_y ? (y > 0 ? std::log10(y) : NAN) : y; }

// The pixels of the points with finite x and plotted y.
std::vector<cv::Point> curve_pixels(const Frame& f, const ChartOptions& o, const std::vector<double>& x,
                                    const std::vector<double>& y) {
  std::vector<cv::Point> pts;
  for (size_t i = 0; i < std::min(x.size(), y.size()); ++i) {
    const double v = axis_y(o, y[i]);
    if (std::isfinite(x[i]) && std::isfinite(v)) pts.push_back({f.px(x[i]), f.py(v)});
  }
  return pts;
}

// `drawn` grows by the pixels of a straight line.
void add_line_pixels(const cv::Mat& image, cv::Point a, cv::Point b, std::vector<cv::Point>& drawn) {
  cv::LineIterator it(image, a, b);
  for (int j = 0; j < it.count; ++j, ++it) drawn.push_back(it.pos());
}

// A polyline in dashes of kDash pixels with kDashGap between, the pattern carried on across the
// points so short segments still show gaps.
constexpr double kDash = 8, kDashGap = 7;
void dashed_polyline(cv::Mat& image, const std::vector<cv::Point>& pts, cv::Scalar c) {
  constexpr double period = kDash + kDashGap;
  double phase = 0;  // how far into the pattern the segment starts
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    const cv::Point2d a = pts[i], b = pts[i + 1];
    const double length = cv::norm(b - a);
    if (length == 0) continue;
    for (double at = 0; at < length;) {
      const double in_pattern = std::fmod(phase + at, period);
      const bool on = in_pattern < kDash;
      const double step = std::max(1e-6, std::min((on ? kDash : period) - in_pattern, length - at));
      if (on) {
        const cv::Point2d p = a + (b - a) * (at / length), q = a + (b - a) * ((at + step) / length);
        cv::line(image, cv::Point(int(std::lround(p.x)), int(std::lround(p.y))),
                 cv::Point(int(std::lround(q.x)), int(std::lround(q.y))), c, 2, cv::LINE_AA);
      }
      at += step;
    }
    phase = std::fmod(phase + length, period);
  }
}

// A line through `pts` (solid or dashed) with markers when there are few; every pixel of the
// path goes to `drawn` (a dash's gaps too: the legend should not sit on the line either).
void draw_curve(Frame& f, const std::vector<cv::Point>& pts, cv::Scalar c, std::vector<cv::Point>& drawn,
                bool dashed = false) {
  if (pts.size() > 1 && dashed) dashed_polyline(f.image, pts, c);
  if (pts.size() > 1 && !dashed) cv::polylines(f.image, pts, false, c, 2, cv::LINE_AA);
  if (pts.size() <= 60)
    for (const auto& p : pts) cv::circle(f.image, p, 3, c, cv::FILLED, cv::LINE_AA);
  for (size_t i = 0; i + 1 < pts.size(); ++i) add_line_pixels(f.image, pts[i], pts[i + 1], drawn);
  if (pts.size() == 1) drawn.push_back(pts[0]);
}

// `image` blended towards `c` by `alpha` where `mask` is set.
void tint(cv::Mat& image, const cv::Mat& mask, cv::Scalar c, double alpha) {
  cv::Mat layer = image.clone();
  layer.setTo(c, mask);
  cv::addWeighted(layer, alpha, image, 1 - alpha, 0, image);
}

// The legend goes in the corner of the plotting area that hides the fewest of `points` (the
// drawn data, in pixels), top right when several tie. An entry whose `dashed` is set shows two dashes.
void legend(Frame& f, const std::vector<std::string>& names, const std::vector<cv::Point>& points = {},
            const std::vector<bool>& dashed = {}) {
  int widest = 0;
  for (const auto& n : names) widest = std::max(widest, text_width(n, 0.45));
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
  if (!names.empty()) cv::rectangle(f.image, box, kWhite, cv::FILLED);
  for (size_t i = 0; i < names.size(); ++i, y += 20) {
    if (i < dashed.size() && dashed[i]) {
      cv::line(f.image, {x, y - 4}, {x + 9, y - 4}, colour(i), 2, cv::LINE_AA);
      cv::line(f.image, {x + 15, y - 4}, {x + 24, y - 4}, colour(i), 2, cv::LINE_AA);
    } else {
      cv::line(f.image, {x, y - 4}, {x + 24, y - 4}, colour(i), 2, cv::LINE_AA);
    }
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
  Bounds bounds;
  for (const auto& s : series)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) bounds.add(s.x[i], axis_y(options, s.y[i]));
  Frame f = bounds.frame(options);
  std::vector<std::string> names;
  std::vector<bool> dashed;
  std::vector<cv::Point> drawn;  // every pixel of every line, for the legend's placement
  for (size_t k = 0; k < series.size(); ++k) {
    names.push_back(series[k].name);
    dashed.push_back(series[k].dashed);
    draw_curve(f, curve_pixels(f, options, series[k].x, series[k].y), colour(k), drawn, series[k].dashed);
  }
  legend(f, names, drawn, dashed);
  write(path, f.image);
}

void band_chart(const std::string& path, const std::vector<Band>& bands, const ChartOptions& options) {
  if (bands.empty()) throw std::invalid_argument("band_chart: no band to draw in " + path);
  Bounds bounds;
  for (const auto& band : bands) {
    const size_t n = band.x.size();
    if (n == 0 || band.y.size() != n || band.low.size() != n || band.high.size() != n)
      throw std::invalid_argument("band_chart: band '" + band.name + "' has " + std::to_string(n) + " x, " +
                                  std::to_string(band.y.size()) + " y, " + std::to_string(band.low.size()) +
                                  " low and " + std::to_string(band.high.size()) +
                                  " high values (they must be as many, and not none)");
    size_t drawable = 0;
    for (size_t i = 0; i < n; ++i) {
      const double y = axis_y(options, band.y[i]), lo = axis_y(options, band.low[i]),
                   hi = axis_y(options, band.high[i]);
      bounds.add(band.x[i], y);
      bounds.add(band.x[i], lo);
      bounds.add(band.x[i], hi);
      drawable += std::isfinite(band.x[i]) && (std::isfinite(y) || (std::isfinite(lo) && std::isfinite(hi)));
    }
    if (drawable == 0) throw std::invalid_argument("band_chart: band '" + band.name + "' has no finite point");
  }
  Frame f = bounds.frame(options);
  // The fills first, each a polygon per run of finite points, so no fill covers a mean line.
  cv::Mat all_fills(f.image.size(), CV_8U, cv::Scalar(0));
  for (size_t k = 0; k < bands.size(); ++k) {
    const Band& band = bands[k];
    std::vector<std::vector<cv::Point>> polygons;
    std::vector<cv::Point> lower, upper;
    auto close_run = [&] {
      if (!lower.empty()) {
        polygons.push_back(lower);
        polygons.back().insert(polygons.back().end(), upper.rbegin(), upper.rend());
      }
      lower.clear(), upper.clear();
    };
    for (size_t i = 0; i < band.x.size(); ++i) {
      const double lo = axis_y(options, band.low[i]), hi = axis_y(options, band.high[i]);
      if (!std::isfinite(band.x[i]) || !std::isfinite(lo) || !std::isfinite(hi)) {
        close_run();
        continue;
      }
      lower.push_back({f.px(band.x[i]), f.py(lo)});
      upper.push_back({f.px(band.x[i]), f.py(hi)});
    }
    close_run();
    cv::Mat mask(f.image.size(), CV_8U, cv::Scalar(0));
    cv::fillPoly(mask, polygons, cv::Scalar(255));
    for (const auto& polygon : polygons) cv::polylines(mask, polygon, true, cv::Scalar(255), 1);  // thin runs
    tint(f.image, mask, colour(k), 0.2);
    all_fills |= mask;
  }
  std::vector<std::string> names;
  std::vector<cv::Point> drawn;  // the lines' pixels, and every 4th of the fills', for the legend
  for (int y = 0; y < all_fills.rows; y += 4)
    for (int x = 0; x < all_fills.cols; x += 4)
      if (all_fills.at<uint8_t>(y, x)) drawn.push_back({x, y});
  for (size_t k = 0; k < bands.size(); ++k) {
    names.push_back(bands[k].name);
    draw_curve(f, curve_pixels(f, options, bands[k].x, bands[k].y), colour(k), drawn);
  }
  legend(f, names, drawn);
  write(path, f.image);
}

void interval_chart(const std::string& path, const std::vector<IntervalRow>& rows,
                    const IntervalChartOptions& options) {
  const ChartOptions& o = options.chart;
  if (rows.empty()) throw std::invalid_argument("interval_chart: no row to draw in " + path);
  if (!std::isfinite(options.reference))
    throw std::invalid_argument("interval_chart: the reference is not finite");
  double lo = options.reference, hi = options.reference;
  for (const auto& r : rows) {
    const std::string row = "interval_chart: row '" + r.label + "': ";
    if (!std::isfinite(r.estimate) || !std::isfinite(r.low) || !std::isfinite(r.high))
      throw std::invalid_argument(row + "estimate, low and high must be finite");
    if (r.low > r.high) throw std::invalid_argument(row + "low is above high");
    if (r.group < 0 || (!options.group_names.empty() && size_t(r.group) >= options.group_names.size()))
      throw std::invalid_argument(row + "group " + std::to_string(r.group) + " has no name (" +
                                  std::to_string(options.group_names.size()) + " group_names)");
    lo = std::min({lo, r.low, r.estimate});
    hi = std::max({hi, r.high, r.estimate});
  }
  const double margin = hi > lo ? 0.05 * (hi - lo) : 0.05;

  // The label column fits the longest label, up to 40% of the width (smaller font, then cut).
  const int column = int(0.4 * o.width);
  int widest = 0;
  for (const auto& r : rows) widest = std::max(widest, text_width(r.label, 0.45));
  const double label_scale = widest > column ? std::max(0.32, 0.45 * column / widest) : 0.45;
  std::vector<std::string> labels;
  widest = 0;
  for (const auto& r : rows) {
    std::string label = r.label;
    while (label.size() > 4 && text_width(label, label_scale) > column)
      label = label.substr(0, label.size() - 4) + "...";
    widest = std::max(widest, text_width(label, label_scale));
    labels.push_back(label);
  }
  const int left = (o.y_label.empty() ? 0 : 28) + 12 + widest + 10;
  const int n = int(rows.size());
  const int strip = options.group_names.empty() ? 0 : int(options.group_names.size()) * 20 + 10;  // legend
  Frame f = start_frame(o, left, strip + n * 22);
  f.x0 = lo - margin, f.x1 = hi + margin;
  const double pitch = double(f.area.height - strip) / n;
  auto row_top = [&](int i) { return f.area.y + strip + int(std::lround(i * pitch)); };
  for (int i = 1; i < n; i += 2)
    cv::rectangle(f.image, cv::Rect(f.area.x, row_top(i), f.area.width, row_top(i + 1) - row_top(i)),
                  {246, 246, 246}, cv::FILLED);
  draw_x_axis(f, o.x_label);
  cv::rectangle(f.image, f.area, kBorder, 1);
  draw_y_label(f, o.y_label);

  std::vector<cv::Point> drawn;  // for the legend's placement
  const int R = f.px(options.reference);
  for (int y = f.area.y + 1; y < f.area.y + f.area.height; y += 10) {
    const cv::Point a(R, y), b(R, std::min(y + 5, f.area.y + f.area.height - 1));
    cv::line(f.image, a, b, {70, 70, 70}, 1);
    add_line_pixels(f.image, a, b, drawn);
  }
  for (int i = 0; i < n; ++i) {
    const IntervalRow& r = rows[size_t(i)];
    const int Y = (row_top(i) + row_top(i + 1)) / 2, a = f.px(r.low), b = f.px(r.high);
    const cv::Scalar c = colour(size_t(r.group));
    cv::line(f.image, {a, Y}, {b, Y}, c, 2, cv::LINE_AA);
    cv::line(f.image, {a, Y - 4}, {a, Y + 4}, c, 2, cv::LINE_AA);
    cv::line(f.image, {b, Y - 4}, {b, Y + 4}, c, 2, cv::LINE_AA);
    cv::circle(f.image, {f.px(r.estimate), Y}, 4, c, cv::FILLED, cv::LINE_AA);
    add_line_pixels(f.image, {a, Y}, {b, Y}, drawn);
    put(f.image, labels[size_t(i)], {f.area.x - 8, Y + 4}, label_scale, 2);
  }
  legend(f, options.group_names, drawn);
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
    cv::Mat mask(f.image.size(), CV_8U, cv::Scalar(0));
    std::vector<cv::Point> outline{{f.px(lo), f.py(0)}};
    for (int b = 0; b < bins; ++b) {
      const int xa = f.px(lo + b * width), xb = f.px(lo + (b + 1) * width), y = f.py(density[k][b]);
      cv::rectangle(mask, cv::Point(xa, y), cv::Point(xb, f.py(0)), cv::Scalar(255), cv::FILLED);
      outline.push_back({xa, y});
      outline.push_back({xb, y});
    }
    outline.push_back({f.px(hi), f.py(0)});
    tint(f.image, mask, colour(k), 0.25);
    cv::polylines(f.image, outline, false, colour(k), 2, cv::LINE_AA);
  }
  legend(f, names);
  write(path, f.image);
}

}  // namespace hipode::plot
