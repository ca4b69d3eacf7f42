#include "nn/losses.hpp"

#include "nn/portable_math.hpp"

namespace hipode::nn {

double mse_loss(ConstMatrixRef pred, ConstMatrixRef target) {
  const Matrix diff = pred - target;
  return sum_of_squares_in_double(diff.data(), static_cast<long>(diff.size())) / static_cast<double>(pred.size());
}

void mse_loss_backward(Matrix& dpred, ConstMatrixRef pred, ConstMatrixRef target, float scale) {
  ensure_shape(dpred, pred.rows(), pred.cols());
  dpred = (2.0f * scale / static_cast<float>(pred.size())) * (pred - target);
}

void gaussian_log_prob(RowVector& logp, ConstMatrixRef y, ConstMatrixRef mean, ConstMatrixRef log_std) {
  const float d = static_cast<float>(y.rows());
  const Matrix terms =
      (-0.5f * ((y - mean).array() * exp(-log_std).array()).square() - log_std.array()).matrix();
  column_sums(logp, terms);
  logp.array() -= static_cast<float>(kHalfLog2Pi) * d;
}

void gaussian_log_prob_backward(Matrix& dmean, Matrix& dlog_std, const RowVector& dlogp, ConstMatrixRef y,
                                ConstMatrixRef mean, ConstMatrixRef log_std) {
  ensure_shape(dmean, y.rows(), y.cols());
  ensure_shape(dlog_std, y.rows(), y.cols());
  const Eigen::ArrayXXf inv_sigma = exp(-log_std).array();
  const Eigen::ArrayXXf z = (y - mean).array() * inv_sigma;
  dmean = ((z * inv_sigma).rowwise() * dlogp.array()).matrix();
  dlog_std = ((z.square() - 1.0f).rowwise() * dlogp.array()).matrix();
}

}  // namespace hipode::nn
