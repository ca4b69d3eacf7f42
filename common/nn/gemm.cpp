#include "nn/gemm.hpp"

#include <stdexcept>

#if defined(__AVX512F__)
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
  if (full_cols < cols)
    transpose_scalar(full_rows, cols - full_cols, src + full_cols * lds, lds, dst + full_cols, ldd);
#else
  transpose_scalar(rows, cols, src, lds, dst, ldd);
#endif
}

#if defined(__AVX512F__)

namespace {

constexpr long kRowTile = 32;  // two zmm of rows
constexpr int kColTile = 12;   // 24 accumulators + 2 A registers + 1 broadcast <= 32 zmm

// One (<= 32) x NR tile of C over the full K. mask0/mask1 cover the rows present.
// What the tile does with its accumulators: optionally add C's old value, then optionally
// add the bias, then optionally clamp at zero.
struct Store {
  bool accumulate = false;
  bool bias = false;
  bool relu = false;
};

template <int NR>
inline void tile(long k_len, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
                 __mmask16 mask0, __mmask16 mask1, Store store, const float* bias) {
  __m512 acc0[NR], acc1[NR];
#pragma GCC unroll 12
  for (int j = 0; j < NR; ++j) {
    acc0[j] = _mm512_setzero_ps();
    acc1[j] = _mm512_setzero_ps();
  }
  const bool full = mask0 == 0xFFFF && mask1 == 0xFFFF;
  for (long k = 0; k < k_len; ++k) {
    const float* ak = a + k * lda;
    const __m512 a0 = full ? _mm512_loadu_ps(ak) : _mm512_maskz_loadu_ps(mask0, ak);
    const __m512 a1 = full ? _mm512_loadu_ps(ak + 16) : _mm512_maskz_loadu_ps(mask1, ak + 16);
    const float* bk = b + k * b_k;
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      const __m512 bb = _mm512_set1_ps(bk[j * b_j]);
      acc0[j] = _mm512_fmadd_ps(a0, bb, acc0[j]);
      acc1[j] = _mm512_fmadd_ps(a1, bb, acc1[j]);
    }
  }
  __m512 bias0 = _mm512_setzero_ps(), bias1 = _mm512_setzero_ps();
  if (store.bias) {
    bias0 = _mm512_maskz_loadu_ps(mask0, bias);
    bias1 = _mm512_maskz_loadu_ps(mask1, bias + 16);
  }
  const __m512 zero = _mm512_setzero_ps();
#pragma GCC unroll 12
  for (int j = 0; j < NR; ++j) {
    float* cj = c + j * ldc;
    __m512 r0 = acc0[j], r1 = acc1[j];
    if (store.accumulate) {
      r0 = _mm512_add_ps(r0, _mm512_maskz_loadu_ps(mask0, cj));
      r1 = _mm512_add_ps(r1, _mm512_maskz_loadu_ps(mask1, cj + 16));
    }
    if (store.bias) {
      r0 = _mm512_add_ps(r0, bias0);
      r1 = _mm512_add_ps(r1, bias1);
    }
    if (store.relu) {
      r0 = _mm512_max_ps(r0, zero);
      r1 = _mm512_max_ps(r1, zero);
    }
    _mm512_mask_storeu_ps(cj, mask0, r0);
    _mm512_mask_storeu_ps(cj + 16, mask1, r1);
  }
}

template <int NR>
void column_block(long m, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
                  Store store, const float* bias) {
  for (long i = 0; i < m; i += kRowTile) {
    const long rows = m - i < kRowTile ? m - i : kRowTile;
    const __mmask16 mask0 = rows >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << rows) - 1);
    const __mmask16 mask1 = rows >= 32 ? 0xFFFF : rows <= 16 ? 0 : static_cast<__mmask16>((1u << (rows - 16)) - 1);
    tile<NR>(k, a + i, lda, b, b_k, b_j, c + i, ldc, mask0, mask1, store, bias ? bias + i : nullptr);
  }
}

using ColumnBlockFn = void (*)(long, long, const float*, long, const float*, long, long, float*, long, Store,
                               const float*);
constexpr ColumnBlockFn kColumnBlocks[kColTile + 1] = {
    nullptr,          column_block<1>, column_block<2>, column_block<3>,  column_block<4>,
    column_block<5>,  column_block<6>, column_block<7>, column_block<8>,  column_block<9>,
    column_block<10>, column_block<11>, column_block<12>};

// K is split into chunks so the A panel of one chunk (M x 256 floats, 256 KiB for M = 256)
// stays in L2 while all column blocks pass: without it the dW product of a large batch
// (CQL: K = 31 x 256) re-streamed all of A from memory for every column block.
constexpr long kDepthBlock = 256;

void gemm_depth_chunk(long m, long n, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c,
                      long ldc, Store store, const float* bias) {
  // Row blocks of 256 keep the A block (256 x depth) in L2 for wide layers (BCQ's 750);
  // within a row block, one B block (depth x 12) stays in L1 while the row tiles stream by.
  constexpr long kRowBlock = 256;
  for (long i0 = 0; i0 < m; i0 += kRowBlock) {
    const long rows = m - i0 < kRowBlock ? m - i0 : kRowBlock;
    for (long j = 0; j < n; j += kColTile) {
      const long cols = n - j < kColTile ? n - j : kColTile;
      kColumnBlocks[cols](rows, k, a + i0, lda, b + j * b_j, b_k, b_j, c + i0 + j * ldc, ldc, store,
                          bias ? bias + i0 : nullptr);
    }
  }
}

}  // namespace

bool gemm_kernel_available(long m) { return m >= 16; }

void gemm(long m, long n, long k, const float* a, long lda, const float* b, long b_k, long b_j, float* c, long ldc,
          GemmEpilogue epilogue, const float* bias) {
  const bool accumulate = epilogue == GemmEpilogue::kAccumulate;
  const bool with_bias = epilogue == GemmEpilogue::kBias || epilogue == GemmEpilogue::kBiasRelu;
  const bool relu = epilogue == GemmEpilogue::kBiasRelu;
  for (long k0 = 0; k0 < k; k0 += kDepthBlock) {
    const long depth = k - k0 < kDepthBlock ? k - k0 : kDepthBlock;
    const bool first = k0 == 0, last = k0 + depth >= k;
    // Later chunks add to what earlier ones stored; bias and ReLU only once, at the end.
    const Store store{accumulate || !first, with_bias && last, relu && last};
    gemm_depth_chunk(m, n, depth, a + k0 * lda, lda, b + k0 * b_k, b_k, b_j, c, ldc, store, bias);
  }
}

#else  // no AVX-512: callers use Eigen

bool gemm_kernel_available(long) { return false; }

void gemm(long, long, long, const float*, long, const float*, long, long, float*, long, GemmEpilogue, const float*) {
  throw std::logic_error("hipode::nn::gemm: built without AVX-512; check gemm_kernel_available() first");
}

#endif

}  // namespace hipode::nn
