#include "nn/portable_math.hpp"

#include <algorithm>
#include <cmath>

namespace hipode::nn {

namespace {

constexpr long kLanes = 8;

// add(partial, x) -> the new partial.
template <class Acc, class T, class Add>
Acc sum_in_lanes(const T* x, long n, Add add) {
  Acc partial[kLanes] = {};
  long i = 0;
  for (; i + kLanes <= n; i += kLanes)
    for (long l = 0; l < kLanes; ++l) partial[l] = add(partial[l], x[i + l]);
  for (long l = 0; i + l < n; ++l) partial[l] = add(partial[l], x[i + l]);
  return ((partial[0] + partial[1]) + (partial[2] + partial[3])) +
         ((partial[4] + partial[5]) + (partial[6] + partial[7]));
}

// Applies a Packet8f function to n floats at x (in place), padding the tail to one packet.
template <class PacketFn, class ScalarFn>
void apply_in_place(float* x, long n, PacketFn packet_fn, [[maybe_unused]] ScalarFn scalar_fn) {
#if defined(__AVX2__) && defined(__FMA__)
  using Eigen::internal::Packet8f;
  long i = 0;
  for (; i + kLanes <= n; i += kLanes)
    Eigen::internal::pstoreu(x + i, packet_fn(Eigen::internal::ploadu<Packet8f>(x + i)));
  if (i < n) {
    float tail[kLanes] = {};
    std::copy(x + i, x + n, tail);
    Eigen::internal::pstoreu(tail, packet_fn(Eigen::internal::ploadu<Packet8f>(tail)));
    std::copy(tail, tail + (n - i), x + i);
  }
#else  // another arithmetic (builds below x86-64-v3 match nothing anyway: gemm.hpp)
  for (long i = 0; i < n; ++i) x[i] = scalar_fn(x[i]);
#endif
}

template <class PacketFn, class ScalarFn>
void apply_in_place(MatrixRef x, PacketFn packet_fn, ScalarFn scalar_fn) {
  if (x.outerStride() == x.rows()) {
    apply_in_place(x.data(), static_cast<long>(x.size()), packet_fn, scalar_fn);
    return;
  }
  for (Eigen::Index c = 0; c < x.cols(); ++c)
    apply_in_place(x.col(c).data(), static_cast<long>(x.rows()), packet_fn, scalar_fn);
}

}  // namespace

float sum(const float* x, long n) {
  return sum_in_lanes<float>(x, n, [](float acc, float v) { return acc + v; });
}

double sum(const double* x, long n) {
  return sum_in_lanes<double>(x, n, [](double acc, double v) { return acc + v; });
}

double sum_in_double(const float* x, long n) {
  return sum_in_lanes<double>(x, n, [](double acc, float v) { return acc + static_cast<double>(v); });
}

double sum_of_squares_in_double(const float* x, long n) {
  // One fused multiply-add per term, written out: the contraction is part of the definition.
  return sum_in_lanes<double>(x, n, [](double acc, float v) {
    const double d = static_cast<double>(v);
    return std::fma(d, d, acc);
  });
}

void add_row_sums(MatrixRef out, ConstMatrixRef x) {
  thread_local Vector sums;
  sums.setZero(x.rows());
  for (Eigen::Index c = 0; c < x.cols(); ++c) sums += x.col(c);
  out.col(0) += sums;
}

void column_sums(RowVector& out, ConstMatrixRef x) {
  out.resize(x.cols());
  for (Eigen::Index c = 0; c < x.cols(); ++c) out(c) = sum(x.col(c).data(), static_cast<long>(x.rows()));
}

void exp_in_place(MatrixRef x) {
  apply_in_place(
      x, [](const auto& p) { return Eigen::internal::pexp(p); }, [](float v) { return std::exp(v); });
}

void tanh_in_place(MatrixRef x) {
  apply_in_place(
      x, [](const auto& p) { return Eigen::internal::ptanh(p); }, [](float v) { return std::tanh(v); });
}

void log1p_in_place(MatrixRef x) {
  apply_in_place(
      x, [](const auto& p) { return Eigen::internal::plog1p(p); }, [](float v) { return std::log1p(v); });
}

void sqrt_in_place(MatrixRef x) {
  apply_in_place(
      x, [](const auto& p) { return Eigen::internal::Packet8f(_mm256_sqrt_ps(p)); },
      [](float v) { return std::sqrt(v); });
}

Matrix exp(ConstMatrixRef x) {
  Matrix y = x;
  exp_in_place(y);
  return y;
}

Matrix tanh(ConstMatrixRef x) {
  Matrix y = x;
  tanh_in_place(y);
  return y;
}

Matrix softplus(ConstMatrixRef x) {
  Matrix y = -x.cwiseAbs();
  exp_in_place(y);
  log1p_in_place(y);
  y += x.cwiseMax(0.0f);
  return y;
}

Matrix sigmoid(ConstMatrixRef x) {
  Matrix y = -x;
  exp_in_place(y);
  return (1.0f / (1.0f + y.array())).matrix();
}

}  // namespace hipode::nn
