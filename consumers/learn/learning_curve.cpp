#include "learn/learning_curve.hpp"

#include "plot/plot.hpp"

namespace hipode::learn {

void draw_learning_curve(const std::string& path, const std::string& title, const std::vector<CurvePoint>& points,
                         int width, int height) {
  plot::Series s{"normalized score (10-episode mean)", {}, {}};
  for (const auto& p : points) {
    s.x.push_back(p.step);
    s.y.push_back(p.score);
  }
  plot::line_chart(path, {s}, {title, "gradient step", "D4RL normalized score", width, height, false});
}

}  // namespace hipode::learn
