#include "nn/layers.hpp"

#include "nn/gemm.hpp"
#include "nn/portable_math.hpp"

namespace hipode::nn {

namespace {
// Before any product of the process (see kEigenL1Bytes).
[[maybe_unused]] const bool kEigenBlockingPinned = [] {
  Eigen::setCpuCacheSizes(kEigenL1Bytes, kEigenL2Bytes, kEigenL3Bytes);
  return true;
}();
}  // namespace

// Products go to the register-tiled kernel (nn/gemm.hpp), which every build of at least AVX2 + FMA
// has; Eigen only for builds below that (another summation order). Sums and tanh come from
// nn/portable_math.hpp, for the same reason: the same bits on every vector width.

void linear_forward(Matrix& out, ConstMatrixRef W, ConstMatrixRef b, ConstMatrixRef in) {
  ensure_shape(out, W.rows(), in.cols());
  if (gemm_kernel_available(W.rows())) {
    gemm(W.rows(), in.cols(), W.cols(), W.data(), W.outerStride(), in.data(), 1, in.outerStride(), out.data(),
         out.outerStride(), GemmEpilogue::kBias, b.data());
    return;
  }
  out.noalias() = W * in;
  out.colwise() += b.col(0);
}

void linear_relu_forward(Matrix& out, ConstMatrixRef W, ConstMatrixRef b, ConstMatrixRef in) {
  ensure_shape(out, W.rows(), in.cols());
  if (gemm_kernel_available(W.rows())) {
    // Bias and ReLU applied to the accumulators before the store: no second pass over out.
    gemm(W.rows(), in.cols(), W.cols(), W.data(), W.outerStride(), in.data(), 1, in.outerStride(), out.data(),
         out.outerStride(), GemmEpilogue::kBiasRelu, b.data());
    return;
  }
  out.noalias() = W * in;
  for (Eigen::Index c = 0; c < out.cols(); ++c) out.col(c) = (out.col(c) + b.col(0)).cwiseMax(0.0f);
}

void linear_backward_params(MatrixRef dW, MatrixRef db, ConstMatrixRef dout, ConstMatrixRef in) {
  if (gemm_kernel_available(dW.rows())) {
    // dW (out x in) += dout (out x B) * in^T: B(k = sample, j = feature) = in(j, k).
    gemm(dW.rows(), dW.cols(), dout.cols(), dout.data(), dout.outerStride(), in.data(), in.outerStride(), 1,
         dW.data(), dW.outerStride(), GemmEpilogue::kAccumulate);
  } else {
    dW.noalias() += dout * in.transpose();
  }
  add_row_sums(db, dout);
}

void linear_backward_input(Matrix& dinp, ConstMatrixRef dout, ConstMatrixRef W) {
  ensure_shape(dinp, W.cols(), dout.cols());
  if (gemm_kernel_available(W.cols())) {
    // The kernel wants A column-major, so W^T is materialised once (in x out, ~8% of the product).
    thread_local Matrix w_transposed;
    ensure_shape(w_transposed, W.cols(), W.rows());
    transpose(W.rows(), W.cols(), W.data(), W.outerStride(), w_transposed.data(), w_transposed.outerStride());
    gemm(W.cols(), dout.cols(), W.rows(), w_transposed.data(), w_transposed.outerStride(), dout.data(), 1,
         dout.outerStride(), dinp.data(), dinp.outerStride(), GemmEpilogue::kStore);
    return;
  }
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
  out = in;
  tanh_in_place(out);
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
    const float m = nn::mean(in.col(c));
    const float var = nn::sum((in.col(c).array() - m).square()) / static_cast<float>(n);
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
    const float mean_dxhat = nn::mean(dxhat);
    const float mean_dxhat_xhat = nn::mean(dxhat * xhat);
    dinp.col(c) = (rstd(c) * (dxhat - mean_dxhat - xhat * mean_dxhat_xhat)).matrix();
  }
}

}  // namespace hipode::nn
