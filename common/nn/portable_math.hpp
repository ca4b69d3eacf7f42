// Sums and element-wise exp / tanh / log1p that give the same bits on every build of at least
// AVX2 + FMA (x86-64-v3, x86-64-v4, native), so a seed trains the same networks whatever vector
// width the compiler was allowed (docs/evidence.md, "Reproducibility").
//
// Why not Eigen's: its reductions (sum, mean, rowwise().sum(), squaredNorm) split the work into
// packets of the build's width (8 floats on AVX2, 16 on AVX-512) and finish the remainder one by
// one, so the same data sums in another order on another build; its AVX-512 exp is another
// polynomial than its AVX2 one, and what does not fill a packet goes to libm.
//
// The orders defined here:
//   sum:       8 partial sums, partial l takes x[l], x[l + 8], x[l + 16], ... in turn, from 0
//              (sums of squares: one fused multiply-add per term);
//              then ((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7)).
//   row sums:  out(i) = ((0 + x(i, 0)) + x(i, 1)) + ...  (column order)
//   exp, tanh, log1p: Eigen's AVX2 (Packet8f) approximations for every element, whatever the
//              build's width; a short tail is padded to one packet. sqrt: correctly rounded.
#pragma once

#include <Eigen/Core>

#include "nn/tensor.hpp"

namespace hipode::nn {

float sum(const float* x, long n);
double sum(const double* x, long n);
// Each float widened to double first, then summed in double in the same order (the losses and
// metrics PyTorch reports from float tensors cast to double).
double sum_in_double(const float* x, long n);
double sum_of_squares_in_double(const float* x, long n);

// Any Eigen float expression: evaluated element-wise into a contiguous buffer (element-wise
// operations are exact per element), then summed as above.
template <class Derived>
float sum(const Eigen::DenseBase<Derived>& x) {
  const Eigen::ArrayXXf values = x.derived().template cast<float>();
  return sum(values.data(), static_cast<long>(values.size()));
}
template <class Derived>
float mean(const Eigen::DenseBase<Derived>& x) {
  return sum(x) / static_cast<float>(x.size());
}
template <class Derived>
double mean_in_double(const Eigen::DenseBase<Derived>& x) {
  const Eigen::ArrayXXf values = x.derived().template cast<float>();
  return sum_in_double(values.data(), static_cast<long>(values.size())) / static_cast<double>(values.size());
}

// out (rows) = the sum over columns of x, in column order; add_row_sums adds them to out.
void add_row_sums(MatrixRef out, ConstMatrixRef x);
// out (1 x cols) = each column's sum (the order of sum above).
void column_sums(RowVector& out, ConstMatrixRef x);

// In place, element by element.
void exp_in_place(MatrixRef x);
void tanh_in_place(MatrixRef x);
void log1p_in_place(MatrixRef x);
// Correctly rounded, vectorised (Eigen's .sqrt() is an estimate under EIGEN_FAST_MATH, and scalar
// with it off, which CMakeLists.txt sets).
void sqrt_in_place(MatrixRef x);

// By value, for expressions: evaluates x, then applies the function.
Matrix exp(ConstMatrixRef x);
Matrix tanh(ConstMatrixRef x);
// log(1 + exp(x)) = max(x, 0) + log1p(exp(-|x|)), the overflow-free form.
Matrix softplus(ConstMatrixRef x);
// 1 / (1 + exp(-x))
Matrix sigmoid(ConstMatrixRef x);

}  // namespace hipode::nn
