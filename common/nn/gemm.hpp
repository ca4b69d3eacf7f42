// Single-threaded float GEMM for the layer shapes of training (M = layer width, N = batch or
// fan-in, any K), with the bias / bias+ReLU epilogue fused into the store.
// Why not Eigen: its result depends on the vector width (its AVX-512 and AVX2 kernels, and its
// narrow-output paths, sum in different orders), so an x86-64-v4 build and an x86-64-v3 build
// trained different networks from the same seed. These kernels (32x12 zmm tile on AVX-512,
// 16x6 ymm tile on AVX2) perform one defined arithmetic (gemm.cpp) and give the same bits on
// both; Eigen's AVX-512 kernel also reached only ~65% of FMA peak on 256^3. Eigen remains the
// fallback for builds without AVX2 + FMA (another arithmetic: their results differ).
//
//   C (M x N) [op]= A (M x K) * B (K x N)
//   A(i, k) = a[i + k lda]                (column-major; callers transpose A^T cases first)
//   B(k, j) = b[k b_k + j b_j]            (b_k = 1, b_j = ldb: plain; b_k = ldb, b_j = 1: B^T)
//   C(i, j) = c[i + j ldc]
#pragma once

#include <cstddef>
#include <vector>

namespace hipode::nn {

enum class GemmEpilogue {
  kStore,       // C = A B
  kAccumulate,  // C += A B
  kBias,        // C = A B + bias (bias: M floats)
  kBiasRelu,    // C = max(A B + bias, 0)
};

// Each C(i, j) sums its products in k order within chunks of this many (gemm.cpp).
inline constexpr long kGemmDepthBlock = 256;

// True if the kernel handles this shape on this build (AVX2 + FMA or AVX-512, and M >= 1).
bool gemm_kernel_available(long m);

void gemm(long m, long n, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
          GemmEpilogue epilogue, const float* bias = nullptr);

// The register tiles of this build (gemm() uses the widest): an AVX-512 build has both, so its tests
// check, on one machine, that the two give the same bits.
enum class GemmKernel { kAvx2, kAvx512 };
std::vector<GemmKernel> gemm_kernels_built();
void gemm_with(GemmKernel kernel, long m, long n, long k, const float* a, long lda, const float* b, long b_k,
               long b_j, float* c, long ldc, GemmEpilogue epilogue, const float* bias = nullptr);

// dst (cols x rows, ldd) = src (rows x cols, lds)^T, cache-blocked (Eigen's plain transpose
// copy cost a third of the W^T D product it feeds).
void transpose(long rows, long cols, const float* src, long lds, float* dst, long ldd);

}  // namespace hipode::nn
