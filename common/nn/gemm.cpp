#include "nn/gemm.hpp"

#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>
#include <vector>

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

namespace hipode::nn {

namespace {

void transpose_scalar(long rows, long cols, const float* src, long lds, float* dst, long ldd) {
  constexpr long kBlock = 16;
  for (long j0 = 0; j0 < cols; j0 += kBlock) {
    const long j1 = j0 + kBlock < cols ? j0 + kBlock : cols;
    for (long i0 = 0; i0 < rows; i0 += kBlock) {
      const long i1 = i0 + kBlock < rows ? i0 + kBlock : rows;
      for (long j = j0; j < j1; ++j)
        for (long i = i0; i < i1; ++i) dst[j + i * ldd] = src[i + j * lds];
    }
  }
}

#if defined(__AVX512F__)
// GCC 12's avx512fintrin.h leaves the pass-through operand of these intrinsics undefined on
// purpose and then warns about it (GCC PR 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
// One 16 x 16 block in registers: load 16 source columns, transpose, store 16 destination
// columns (the usual unpack / shuffle / shuffle_f32x4 ladder).
inline void transpose_16x16(const float* src, long lds, float* dst, long ldd) {
  __m512 r[16], t[16];
  for (int i = 0; i < 16; ++i) r[i] = _mm512_loadu_ps(src + i * lds);
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  for (int i = 0; i < 4; ++i) {
    r[4 * i + 0] = _mm512_shuffle_ps(t[4 * i + 0], t[4 * i + 2], _MM_SHUFFLE(1, 0, 1, 0));
    r[4 * i + 1] = _mm512_shuffle_ps(t[4 * i + 0], t[4 * i + 2], _MM_SHUFFLE(3, 2, 3, 2));
    r[4 * i + 2] = _mm512_shuffle_ps(t[4 * i + 1], t[4 * i + 3], _MM_SHUFFLE(1, 0, 1, 0));
    r[4 * i + 3] = _mm512_shuffle_ps(t[4 * i + 1], t[4 * i + 3], _MM_SHUFFLE(3, 2, 3, 2));
  }
  for (int h = 0; h < 2; ++h)
    for (int i = 0; i < 4; ++i) {
      t[8 * h + i] = _mm512_shuffle_f32x4(r[8 * h + i], r[8 * h + 4 + i], 0x88);
      t[8 * h + 4 + i] = _mm512_shuffle_f32x4(r[8 * h + i], r[8 * h + 4 + i], 0xdd);
    }
  for (int i = 0; i < 8; ++i) {
    r[i] = _mm512_shuffle_f32x4(t[i], t[8 + i], 0x88);
    r[8 + i] = _mm512_shuffle_f32x4(t[i], t[8 + i], 0xdd);
  }
  for (int i = 0; i < 16; ++i) _mm512_storeu_ps(dst + i * ldd, r[i]);
}
#pragma GCC diagnostic pop
#endif

}  // namespace

void transpose(long rows, long cols, const float* src, long lds, float* dst, long ldd) {
#if defined(__AVX512F__)
  const long full_rows = rows / 16 * 16, full_cols = cols / 16 * 16;
  for (long j = 0; j < full_cols; j += 16)
    for (long i = 0; i < full_rows; i += 16) transpose_16x16(src + i + j * lds, lds, dst + j + i * ldd, ldd);
  // Ragged edges: the last rows (all columns) and the last columns (full rows only).
  if (full_rows < rows) transpose_scalar(rows - full_rows, cols, src + full_rows, lds, dst + full_rows * ldd, ldd);
  if (full_cols < cols) transpose_scalar(full_rows, cols - full_cols, src + full_cols * lds, lds, dst + full_cols, ldd);
#else
  transpose_scalar(rows, cols, src, lds, dst, ldd);
#endif
}

// The arithmetic every kernel below performs, whatever its vector width, so that every build
// (x86-64-v3, x86-64-v4) gives the same bits: each C(i, j) accumulates its products in k order
// with one fused multiply-add per k, from zero, within chunks of kGemmDepthBlock; the first chunk's
// sum is stored (or added to C's old value), each later chunk's sum is added to what is stored;
// after the last chunk the bias is added, then ReLU is applied. tests/nn/gemm_test.cpp checks
// every kernel against a scalar loop of exactly this arithmetic.
//
// K is split into chunks so the A panel of one chunk (M x 256 floats, 256 KiB for M = 256)
// stays in L2 while all column blocks pass: without it the dW product of a large batch
// (CQL: K = 31 x 256) re-streamed all of A from memory for every column block.
#if defined(__AVX2__) && defined(__FMA__)

namespace {

// What a tile does with its accumulators: optionally add C's old value, then optionally add the
// bias, then optionally clamp at zero.
struct Store {
  bool accumulate = false;
  bool bias = false;
  bool relu = false;
};

// One vector register of floats, for the narrow path (gemm_narrow_chunk).
struct Ymm {
  static constexpr int kWidth = 8;
  using V = __m256;
  static V zero() { return _mm256_setzero_ps(); }
  static V load(const float* p) { return _mm256_loadu_ps(p); }
  static V broadcast(float x) { return _mm256_set1_ps(x); }
  static V fma(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static void store(float* p, V v) { _mm256_storeu_ps(p, v); }
};

#if defined(__AVX512F__)

struct Zmm {
  static constexpr int kWidth = 16;
  using V = __m512;
  static V zero() { return _mm512_setzero_ps(); }
  static V load(const float* p) { return _mm512_loadu_ps(p); }
  static V broadcast(float x) { return _mm512_set1_ps(x); }
  static V fma(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  static void store(float* p, V v) { _mm512_storeu_ps(p, v); }
};

struct Avx512Tile {
  static constexpr long kRowTile = 32;  // two zmm of rows
  static constexpr int kColTile = 12;   // 24 accumulators + 2 A registers + 1 broadcast <= 32 zmm
  using Vec = Zmm;

  // One (<= 32) x NR tile of C over one depth chunk.
  template <int NR, bool kBothHalves>
  static void tile(long k_len, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
                   long rows, Store store, const float* bias) {
    const __mmask16 mask0 = rows >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << rows) - 1);
    const __mmask16 mask1 = rows >= 32 ? 0xFFFF : rows <= 16 ? 0 : static_cast<__mmask16>((1u << (rows - 16)) - 1);
    __m512 acc0[NR], acc1[NR];
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      acc0[j] = _mm512_setzero_ps();
      acc1[j] = _mm512_setzero_ps();  // unused (removed) when !kBothHalves
    }
    const bool full = rows == kRowTile;
    for (long k = 0; k < k_len; ++k) {
      const float* ak = a + k * lda;
      const __m512 a0 = full ? _mm512_loadu_ps(ak) : _mm512_maskz_loadu_ps(mask0, ak);
      const __m512 a1 = !kBothHalves ? a0 : full ? _mm512_loadu_ps(ak + 16) : _mm512_maskz_loadu_ps(mask1, ak + 16);
      const float* bk = b + k * b_k;
#pragma GCC unroll 12
      for (int j = 0; j < NR; ++j) {
        const __m512 bb = _mm512_set1_ps(bk[j * b_j]);
        acc0[j] = _mm512_fmadd_ps(a0, bb, acc0[j]);
        if constexpr (kBothHalves) acc1[j] = _mm512_fmadd_ps(a1, bb, acc1[j]);
      }
    }
    __m512 bias0 = _mm512_setzero_ps(), bias1 = _mm512_setzero_ps();
    if (store.bias) {
      bias0 = _mm512_maskz_loadu_ps(mask0, bias);
      if constexpr (kBothHalves) bias1 = _mm512_maskz_loadu_ps(mask1, bias + 16);
    }
    const __m512 zero = _mm512_setzero_ps();
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      float* cj = c + j * ldc;
      __m512 r0 = acc0[j], r1 = acc1[j];
      if (store.accumulate) {
        r0 = _mm512_add_ps(r0, _mm512_maskz_loadu_ps(mask0, cj));
        if constexpr (kBothHalves) r1 = _mm512_add_ps(r1, _mm512_maskz_loadu_ps(mask1, cj + 16));
      }
      if (store.bias) {
        r0 = _mm512_add_ps(r0, bias0);
        if constexpr (kBothHalves) r1 = _mm512_add_ps(r1, bias1);
      }
      if (store.relu) {
        r0 = _mm512_max_ps(r0, zero);
        if constexpr (kBothHalves) r1 = _mm512_max_ps(r1, zero);
      }
      _mm512_mask_storeu_ps(cj, mask0, r0);
      if constexpr (kBothHalves) _mm512_mask_storeu_ps(cj + 16, mask1, r1);
    }
  }
};

#endif

// Built into AVX-512 builds too, so their tests check it against the AVX-512 tile on one machine.
struct Avx2Tile {
  static constexpr long kRowTile = 16;  // two ymm of rows
  static constexpr int kColTile = 6;    // 12 accumulators + 2 A registers + 1 broadcast <= 16 ymm
  using Vec = Ymm;

  // Lane l of the mask is loaded / stored when l < n (n may be <= 0 or >= 8).
  static __m256i lanes_below(long n) {
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    const int bound = static_cast<int>(n < 0 ? 0 : n > 8 ? 8 : n);
    return _mm256_cmpgt_epi32(_mm256_set1_epi32(bound), lane);
  }

  // One (<= 16) x NR tile of C over one depth chunk; the same arithmetic as the AVX-512 tile.
  template <int NR, bool kBothHalves>
  static void tile(long k_len, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
                   long rows, Store store, const float* bias) {
    const __m256i mask0 = lanes_below(rows), mask1 = lanes_below(rows - 8);
    __m256 acc0[NR], acc1[NR];
#pragma GCC unroll 6
    for (int j = 0; j < NR; ++j) {
      acc0[j] = _mm256_setzero_ps();
      acc1[j] = _mm256_setzero_ps();  // unused (removed) when !kBothHalves
    }
    const bool full = rows == kRowTile;
    for (long k = 0; k < k_len; ++k) {
      const float* ak = a + k * lda;
      const __m256 a0 = full ? _mm256_loadu_ps(ak) : _mm256_maskload_ps(ak, mask0);
      const __m256 a1 = !kBothHalves ? a0 : full ? _mm256_loadu_ps(ak + 8) : _mm256_maskload_ps(ak + 8, mask1);
      const float* bk = b + k * b_k;
#pragma GCC unroll 6
      for (int j = 0; j < NR; ++j) {
        const __m256 bb = _mm256_broadcast_ss(bk + j * b_j);
        acc0[j] = _mm256_fmadd_ps(a0, bb, acc0[j]);
        if constexpr (kBothHalves) acc1[j] = _mm256_fmadd_ps(a1, bb, acc1[j]);
      }
    }
    __m256 bias0 = _mm256_setzero_ps(), bias1 = _mm256_setzero_ps();
    if (store.bias) {
      bias0 = _mm256_maskload_ps(bias, mask0);
      if constexpr (kBothHalves) bias1 = _mm256_maskload_ps(bias + 8, mask1);
    }
    const __m256 zero = _mm256_setzero_ps();
#pragma GCC unroll 6
    for (int j = 0; j < NR; ++j) {
      float* cj = c + j * ldc;
      __m256 r0 = acc0[j], r1 = acc1[j];
      if (store.accumulate) {
        r0 = _mm256_add_ps(r0, _mm256_maskload_ps(cj, mask0));
        if constexpr (kBothHalves) r1 = _mm256_add_ps(r1, _mm256_maskload_ps(cj + 8, mask1));
      }
      if (store.bias) {
        r0 = _mm256_add_ps(r0, bias0);
        if constexpr (kBothHalves) r1 = _mm256_add_ps(r1, bias1);
      }
      if (store.relu) {
        r0 = _mm256_max_ps(r0, zero);
        if constexpr (kBothHalves) r1 = _mm256_max_ps(r1, zero);
      }
      _mm256_maskstore_ps(cj, mask0, r0);
      if constexpr (kBothHalves) _mm256_maskstore_ps(cj + 8, mask1, r1);
    }
  }
};

template <class Tile, int NR>
void column_block(long m, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
                  Store store, const float* bias) {
  for (long i = 0; i < m; i += Tile::kRowTile) {
    const long rows = m - i < Tile::kRowTile ? m - i : Tile::kRowTile;
    // A tile whose rows fit one register's lanes skips the other register (few-row outputs).
    if (rows > Tile::kRowTile / 2)
      Tile::template tile<NR, true>(k, a + i, lda, b, b_k, b_j, c + i, ldc, rows, store, bias ? bias + i : nullptr);
    else
      Tile::template tile<NR, false>(k, a + i, lda, b, b_k, b_j, c + i, ldc, rows, store, bias ? bias + i : nullptr);
  }
}

using ColumnBlockFn = void (*)(long, long, const float*, long, const float*, long, long, float*, long, Store,
                               const float*);
// [cols] -> the column block of that many columns (1..kColTile).
template <class Tile, int... NR>
constexpr auto column_blocks(std::integer_sequence<int, NR...>) {
  return std::array<ColumnBlockFn, sizeof...(NR) + 1>{nullptr, column_block<Tile, NR + 1>...};
}

template <class Tile>
void gemm_depth_chunk(long m, long n, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c,
                      long ldc, Store store, const float* bias) {
  static constexpr auto kColumnBlocks = column_blocks<Tile>(std::make_integer_sequence<int, Tile::kColTile>{});
  // Row blocks of 256 keep the A block (256 x depth) in L2 for wide layers (BCQ's 750);
  // within a row block, one B block (depth x kColTile) stays in L1 while the row tiles stream by.
  constexpr long kRowBlock = 256;
  for (long i0 = 0; i0 < m; i0 += kRowBlock) {
    const long rows = m - i0 < kRowBlock ? m - i0 : kRowBlock;
    for (long j = 0; j < n; j += Tile::kColTile) {
      const long cols = n - j < Tile::kColTile ? n - j : Tile::kColTile;
      kColumnBlocks[cols](rows, k, a + i0, lda, b + j * b_j, b_k, b_j, c + i0 + j * ldc, ldc, store,
                          bias ? bias + i0 : nullptr);
    }
  }
}

// C(i, j) once its chunk's sum is in registers: the same epilogue as the tiles', one element at a time.
inline void finish(float sum, long i, long j, float* c, long ldc, Store store, const float* bias) {
  float r = sum;
  if (store.accumulate) r = r + c[i + j * ldc];
  if (store.bias) r = r + bias[i];
  if (store.relu) r = r > 0.0f ? r : 0.0f;  // as max_ps(r, 0): NaN and -0 give +0
  c[i + j * ldc] = r;
}

// NV vectors of C's row i, from column j, over one depth chunk; bt(j, k) = bt[j + k ldbt] = B(k, j).
template <class Vec, int NV>
void narrow_block(long i, long j, long k_len, const float* a, long lda, const float* bt, long ldbt, float* c,
                  long ldc, Store store, const float* bias) {
  typename Vec::V acc[NV];
  for (int r = 0; r < NV; ++r) acc[r] = Vec::zero();
  for (long k = 0; k < k_len; ++k) {
    const typename Vec::V ak = Vec::broadcast(a[i + k * lda]);
    const float* bk = bt + j + k * ldbt;
    for (int r = 0; r < NV; ++r) acc[r] = Vec::fma(ak, Vec::load(bk + r * Vec::kWidth), acc[r]);
  }
  float sums[NV * Vec::kWidth];
  for (int r = 0; r < NV; ++r) Vec::store(sums + r * Vec::kWidth, acc[r]);
  for (int l = 0; l < NV * Vec::kWidth; ++l) finish(sums[l], i, j + l, c, ldc, store, bias);
}

// Outputs of a few rows (a critic's Q, an actor's action): the tile's lanes would run along rows
// that are not there, so here they run along C's columns, the same arithmetic per element (one
// fused multiply-add per k, from zero, in k order).
template <class Vec>
void gemm_narrow_chunk(long m, long n, long k_len, const float* a, long lda, const float* bt, long ldbt, float* c,
                       long ldc, Store store, const float* bias) {
  constexpr int kVectors = 8;
  for (long i = 0; i < m; ++i) {
    long j = 0;
    for (; j + kVectors * Vec::kWidth <= n; j += kVectors * Vec::kWidth)
      narrow_block<Vec, kVectors>(i, j, k_len, a, lda, bt, ldbt, c, ldc, store, bias);
    for (; j + Vec::kWidth <= n; j += Vec::kWidth)
      narrow_block<Vec, 1>(i, j, k_len, a, lda, bt, ldbt, c, ldc, store, bias);
    for (; j < n; ++j) {
      float sum = 0.0f;
      for (long k = 0; k < k_len; ++k) sum = std::fma(a[i + k * lda], bt[j + k * ldbt], sum);
      finish(sum, i, j, c, ldc, store, bias);
    }
  }
}

template <class Tile>
void gemm_with_tile(long m, long n, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c,
                    long ldc, GemmEpilogue epilogue, const float* bias) {
  const bool accumulate = epilogue == GemmEpilogue::kAccumulate;
  const bool with_bias = epilogue == GemmEpilogue::kBias || epilogue == GemmEpilogue::kBiasRelu;
  const bool relu = epilogue == GemmEpilogue::kBiasRelu;
  // A few rows and B^T's layout (the output layers' dW): the lanes run along C's columns
  // (gemm_narrow_chunk), which reads B one row at a time. Other few-row products (their forward,
  // whose B is column-major) use the tile's half-height variant: transposing B cost more than it saved.
  const bool narrow = m < Tile::kRowTile / 2 && b_j == 1;
  // k = 0 still makes one (empty) chunk: C = bias, or C unchanged when accumulating.
  for (long k0 = 0; k0 == 0 || k0 < k; k0 += kGemmDepthBlock) {
    const long depth = k - k0 < kGemmDepthBlock ? k - k0 : kGemmDepthBlock;
    const bool first = k0 == 0, last = k0 + depth >= k;
    // Later chunks add to what earlier ones stored; bias and ReLU only once, at the end.
    const Store store{accumulate || !first, with_bias && last, relu && last};
    if (narrow)
      gemm_narrow_chunk<typename Tile::Vec>(m, n, depth, a + k0 * lda, lda, b + k0 * b_k, b_k, c, ldc, store, bias);
    else
      gemm_depth_chunk<Tile>(m, n, depth, a + k0 * lda, lda, b + k0 * b_k, b_k, b_j, c, ldc, store, bias);
  }
}

}  // namespace

bool gemm_kernel_available(long m) { return m >= 1; }

std::vector<GemmKernel> gemm_kernels_built() {
#if defined(__AVX512F__)
  return {GemmKernel::kAvx2, GemmKernel::kAvx512};
#else
  return {GemmKernel::kAvx2};
#endif
}

void gemm_with(GemmKernel kernel, long m, long n, long k, const float* a, long lda, const float* b, long b_k, long b_j,
               float* c, long ldc, GemmEpilogue epilogue, const float* bias) {
#if defined(__AVX512F__)
  if (kernel == GemmKernel::kAvx512)
    return gemm_with_tile<Avx512Tile>(m, n, k, a, lda, b, b_k, b_j, c, ldc, epilogue, bias);
#endif
  if (kernel != GemmKernel::kAvx2) throw std::invalid_argument("hipode::nn::gemm_with: kernel not built");
  gemm_with_tile<Avx2Tile>(m, n, k, a, lda, b, b_k, b_j, c, ldc, epilogue, bias);
}

void gemm(long m, long n, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
          GemmEpilogue epilogue, const float* bias) {
#if defined(__AVX512F__)
  gemm_with_tile<Avx512Tile>(m, n, k, a, lda, b, b_k, b_j, c, ldc, epilogue, bias);
#else
  gemm_with_tile<Avx2Tile>(m, n, k, a, lda, b, b_k, b_j, c, ldc, epilogue, bias);
#endif
}

#else  // no AVX2 + FMA: callers use Eigen (another arithmetic: see above)

bool gemm_kernel_available(long) { return false; }

std::vector<GemmKernel> gemm_kernels_built() { return {}; }

void gemm_with(GemmKernel, long, long, long, const float*, long, const float*, long, long, float*, long, GemmEpilogue,
               const float*) {
  throw std::logic_error("hipode::nn::gemm_with: built without AVX2 + FMA");
}

void gemm(long, long, long, const float*, long, const float*, long, long, float*, long, GemmEpilogue, const float*) {
  throw std::logic_error("hipode::nn::gemm: built without AVX2 + FMA; check gemm_kernel_available() first");
}

#endif

}  // namespace hipode::nn
