// Single-threaded float GEMM for the layer shapes of training (M = layer width >= 16,
// N = batch or fan-in, any K), with the bias / bias+ReLU epilogue fused into the store.
// Why not Eigen: Eigen's AVX-512 kernel (48x4 tile, 12 accumulators, with packing) reaches
// ~65% of FMA peak on 256^3; a 32x12 register tile (24 accumulators) streaming column-major
// operands directly does better on these L2-resident sizes. Eigen remains the fallback for
// narrow outputs and non-AVX-512 builds.
//
//   C (M x N) [op]= A (M x K) * B (K x N)
//   A(i, k) = a[i + k lda]                (column-major; callers transpose A^T cases first)
//   B(k, j) = b[k b_k + j b_j]            (b_k = 1, b_j = ldb: plain; b_k = ldb, b_j = 1: B^T)
//   C(i, j) = c[i + j ldc]
#pragma once

#include <cstddef>

namespace hipode::nn {

enum class GemmEpilogue {
  kStore,       // C = A B
  kAccumulate,  // C += A B
  kBias,        // C = A B + bias (bias: M floats)
  kBiasRelu,    // C = max(A B + bias, 0)
};

// True if the kernel handles this shape on this build (AVX-512 and M >= 16).
bool gemm_kernel_available(long m);

void gemm(long m, long n, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
          GemmEpilogue epilogue, const float* bias = nullptr);

// dst (cols x rows, ldd) = src (rows x cols, lds)^T, cache-blocked (Eigen's plain transpose
// copy cost a third of the W^T D product it feeds).
void transpose(long rows, long cols, const float* src, long lds, float* dst, long ldd);

}  // namespace hipode::nn
