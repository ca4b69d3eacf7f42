#include "nn/layers.hpp"

namespace hipode::nn {

void linear_forward(Matrix& out, ConstMatrixRef W, ConstMatrixRef b, ConstMatrixRef in) {
  ensure_shape(out, W.rows(), in.cols());
  out.noalias() = W * in;
  out.colwise() += b.col(0);
}

void linear_relu_forward(Matrix& out, ConstMatrixRef W, ConstMatrixRef b, ConstMatrixRef in) {
  ensure_shape(out, W.rows(), in.cols());
  out.noalias() = W * in;
  for (Eigen::Index c = 0; c < out.cols(); ++c) out.col(c) = (out.col(c) + b.col(0)).cwiseMax(0.0f);
}

void linear_backward_params(MatrixRef dW, MatrixRef db, ConstMatrixRef dout, ConstMatrixRef in) {
  dW.noalias() += dout * in.transpose();
  db.col(0) += dout.rowwise().sum();
}

void linear_backward_input(Matrix& dinp, ConstMatrixRef dout, ConstMatrixRef W) {
  ensure_shape(dinp, W.cols(), dout.cols());
  dinp.noalias() = W.transpose() * dout;
}

void relu_forward(Matrix& out, ConstMatrixRef in) {
  ensure_shape(out, in.rows(), in.cols());
  out = in.cwiseMax(0.0f);
}

void relu_backward(MatrixRef grad, ConstMatrixRef out) {
  grad = (out.array() > 0.0f).select(grad, 0.0f);
}

void tanh_forward(Matrix& out, ConstMatrixRef in) {
  ensure_shape(out, in.rows(), in.cols());
  out = in.array().tanh().matrix();
}

void tanh_backward(MatrixRef grad, ConstMatrixRef out) {
  grad.array() *= 1.0f - out.array().square();
}

void layernorm_forward(Matrix& out, RowVector& mean, RowVector& rstd, ConstMatrixRef in,
                       ConstMatrixRef gamma, ConstMatrixRef beta) {
  const Eigen::Index n = in.rows();
  ensure_shape(out, n, in.cols());
  mean.resize(in.cols());
  rstd.resize(in.cols());
  for (Eigen::Index c = 0; c < in.cols(); ++c) {
    const float m = in.col(c).mean();
    const float var = (in.col(c).array() - m).square().sum() / static_cast<float>(n);
    const float r = 1.0f / std::sqrt(var + kLayerNormEps);
    mean(c) = m;
    rstd(c) = r;
    out.col(c) = (((in.col(c).array() - m) * r) * gamma.col(0).array() + beta.col(0).array()).matrix();
  }
}

void layernorm_backward(Matrix& dinp, MatrixRef dgamma, MatrixRef dbeta, ConstMatrixRef dout,
                        ConstMatrixRef in, const RowVector& mean, const RowVector& rstd,
                        ConstMatrixRef gamma) {
  const Eigen::Index n = in.rows();
  ensure_shape(dinp, n, in.cols());
  for (Eigen::Index c = 0; c < in.cols(); ++c) {
    Eigen::ArrayXf xhat = (in.col(c).array() - mean(c)) * rstd(c);
    Eigen::ArrayXf dxhat = dout.col(c).array() * gamma.col(0).array();
    dgamma.col(0).array() += dout.col(c).array() * xhat;
    dbeta.col(0) += dout.col(c);
    const float mean_dxhat = dxhat.mean();
    const float mean_dxhat_xhat = (dxhat * xhat).mean();
    dinp.col(c) = (rstd(c) * (dxhat - mean_dxhat - xhat * mean_dxhat_xhat)).matrix();
  }
}

}  // namespace hipode::nn
