// learning_curve.png of a run: the D4RL normalized score of every evaluation against the
// gradient step, drawn by common/plot (axes with ticks and labels, a title naming algorithm and data).
#pragma once

#include <string>
#include <vector>

namespace hipode::learn {

struct CurvePoint {
  double step;
  double score;
};

// Writes a PNG (width x height pixels); throws std::runtime_error if it cannot be written.
void draw_learning_curve(const std::string& path, const std::string& title, const std::vector<CurvePoint>& points,
                         int width = 900, int height = 560);

}  // namespace hipode::learn
