// Layer forward/backward pairs (llm.c style, no autograd).
//   <layer>_forward(out, ..., in, params...)      caches nothing itself: the caller keeps
//                                                 what backward needs (inputs / outputs)
//   <layer>_backward_*(...)                       parameter grads ACCUMULATE (+=);
//                                                 input grads are assigned
// Layout: features x batch, column-major (one sample per column).
#pragma once

#include "nn/tensor.hpp"

namespace hipode::nn {

// For Eigen's products (the layers' fallback below AVX2 + FMA, nn/gemm.hpp, and any product written
// with Eigen elsewhere): Eigen sizes its product blocks from the cache sizes it reads from the CPU, and a product deeper
// than one block (k above ~288 floats for a 32 KiB L1) sums its blocks separately: the same build
// would compute other floats on a CPU with another L1 (48 KiB on newer Intel cores). This library
// pins them to Eigen's own x86 defaults when it loads (layers.cpp), so results depend on the build
// alone (docs/evidence.md, "Reproducibility").
inline constexpr std::ptrdiff_t kEigenL1Bytes = 32 * 1024;
inline constexpr std::ptrdiff_t kEigenL2Bytes = 256 * 1024;
inline constexpr std::ptrdiff_t kEigenL3Bytes = 2 * 1024 * 1024;

// ---- Linear: out = W in + b --------------------------------------------------------
// out (out x B), W (out x in), b (out x 1), in (in x B)
void linear_forward(Matrix& out, ConstMatrixRef W, ConstMatrixRef b, ConstMatrixRef in);
// Fused: out = max(W in + b, 0); one pass over out after the GEMM instead of two.
void linear_relu_forward(Matrix& out, ConstMatrixRef W, ConstMatrixRef b, ConstMatrixRef in);
// dW (out x in) += dout in^T ; db (out x 1) += sum over batch of dout
void linear_backward_params(MatrixRef dW, MatrixRef db, ConstMatrixRef dout, ConstMatrixRef in);
// dinp (in x B) = W^T dout
void linear_backward_input(Matrix& dinp, ConstMatrixRef dout, ConstMatrixRef W);

// ---- Elementwise activations (backward works in place on the incoming gradient) ------
void relu_forward(Matrix& out, ConstMatrixRef in);
// grad (n x B) *= (out > 0), out is the forward output
void relu_backward(MatrixRef grad, ConstMatrixRef out);
void tanh_forward(Matrix& out, ConstMatrixRef in);
// grad (n x B) *= 1 - out^2, out is the forward output
void tanh_backward(MatrixRef grad, ConstMatrixRef out);

// ---- LayerNorm over the feature axis of each column (PyTorch eps 1e-5) -------------
constexpr float kLayerNormEps = 1e-5f;
// out (n x B) = gamma * (in - mean) * rstd + beta ; mean, rstd (1 x B) cached for backward
void layernorm_forward(Matrix& out, RowVector& mean, RowVector& rstd, ConstMatrixRef in,
                       ConstMatrixRef gamma, ConstMatrixRef beta);
// dinp (n x B) assigned; dgamma, dbeta (n x 1) accumulate. in/mean/rstd from forward.
void layernorm_backward(Matrix& dinp, MatrixRef dgamma, MatrixRef dbeta, ConstMatrixRef dout,
                        ConstMatrixRef in, const RowVector& mean, const RowVector& rstd,
                        ConstMatrixRef gamma);

}  // namespace hipode::nn
