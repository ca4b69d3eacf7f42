// Central finite-difference gradient checks for float32 code.
// Losses are accumulated in double; the step h and tolerances are chosen for float
// round-off (error ~ 1e-7 |L| / h) and truncation (~ h^2 f'''). Coordinates whose
// +-h evaluations cross a ReLU kink (detected by a caller-supplied signature of the
// activation masks) are skipped: finite differences are meaningless there.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "nn/rng.hpp"
#include "nn/tensor.hpp"

namespace hipode::nn::testing {

struct GradCheckOptions {
  float step = 1e-3f;
  double atol = 2e-3;
  double rtol = 2e-2;
  int max_coords = 40;         // coordinates sampled per buffer (all if smaller)
  double max_skip_fraction = 0.2;
};

struct GradCheckResult {
  int checked = 0;
  int skipped = 0;
  int failed = 0;
  std::string report;  // first failures, for the assertion message
  bool ok(const GradCheckOptions& o) const {
    return failed == 0 && checked > 0 && skipped <= o.max_skip_fraction * (checked + skipped);
  }
};

using Signature = std::vector<unsigned char>;

// values/analytic: the float buffer being perturbed and its analytic gradient (same size).
inline GradCheckResult check_gradient(float* values, const float* analytic, Eigen::Index size,
                                      const std::function<double()>& loss,
                                      const std::function<Signature()>& signature, Rng& rng,
                                      const GradCheckOptions& options = {}, const std::string& label = "") {
  GradCheckResult result;
  std::vector<Eigen::Index> coords;
  if (size <= options.max_coords) {
    for (Eigen::Index i = 0; i < size; ++i) coords.push_back(i);
  } else {
    for (int k = 0; k < options.max_coords; ++k) coords.push_back(static_cast<Eigen::Index>(rng.below(size)));
  }
  std::ostringstream report;
  for (Eigen::Index i : coords) {
    const float original = values[i];
    Signature base_sig = signature ? signature() : Signature{};
    values[i] = original + options.step;
    const double plus = loss();
    Signature plus_sig = signature ? signature() : Signature{};
    values[i] = original - options.step;
    const double minus = loss();
    Signature minus_sig = signature ? signature() : Signature{};
    values[i] = original;
    loss();  // restore caches to the unperturbed state
    if (signature && (plus_sig != base_sig || minus_sig != base_sig)) {
      ++result.skipped;
      continue;
    }
    // Divide by the step actually applied in float.
    const double h = (static_cast<double>(original + options.step) - static_cast<double>(original - options.step));
    const double numeric = (plus - minus) / h;
    const double a = analytic[i];
    ++result.checked;
    if (std::abs(a - numeric) > options.atol + options.rtol * std::max(std::abs(a), std::abs(numeric))) {
      if (result.failed < 5)
        report << label << "[" << i << "]: analytic " << a << " numeric " << numeric << "\n";
      ++result.failed;
    }
  }
  result.report = report.str();
  return result;
}

// A random projection R so that loss = sum(out .* R) exercises every output.
inline double project(ConstMatrixRef out, ConstMatrixRef weights) {
  return (out.cast<double>().array() * weights.cast<double>().array()).sum();
}

}  // namespace hipode::nn::testing
