#include "models/nn/packed_weights.hpp"

#include <algorithm>
#include <stdexcept>
#include <unordered_map>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include "models/nn/kernels.hpp"

namespace funco::nn {

namespace {
constexpr int64_t kPanel = 32;  // output columns per panel: two 16-float vectors
thread_local PackedWeights* t_in_use = nullptr;
}  // namespace

PackedWeights::Use::Use(PackedWeights& cache) : previous_(t_in_use) { t_in_use = &cache; }
PackedWeights::Use::~Use() { t_in_use = previous_; }

const kern::PackedWeight* PackedWeights::lookup(const Var& W) {
  PackedWeights* c = t_in_use;
  if (!c || !kern::packing_supported() || !W.requires_grad() || W.dim() != 2 || !W.value().is_contiguous()) return nullptr;
  Entry& e = c->entries_[W.node().get()];
  if (!e.node || e.version != W.node()->version) {
    e.node = W.node();
    e.version = W.node()->version;
    kern::pack_weight(W.value().data(), W.size(0), W.size(1), e.packed);
  }
  return &e.packed;
}

namespace kern {

void pack_weight(const float* W, int64_t N, int64_t K, PackedWeight& out) {
  const int64_t np = (N + kPanel - 1) / kPanel;
  out.N = N, out.K = K;
  out.panels.assign(size_t(np * K * kPanel), 0.f);
  for (int64_t p = 0; p < np; ++p)
    for (int64_t j = 0; j < std::min(kPanel, N - p * kPanel); ++j) {
      const float* w = W + (p * kPanel + j) * K;
      float* dst = out.panels.data() + p * K * kPanel + j;
      for (int64_t k = 0; k < K; ++k) dst[k * kPanel] = w[k];
    }
}

#ifdef __AVX512F__
namespace {
// MR rows of C (ncols ≤ 32 columns of one panel) += A rows · panel, over all K.
template <int MR>
void panel_rows(int64_t K, const float* A, int64_t lda, const float* P, float* C, int64_t ldc, int64_t ncols) {
  __m512 acc[MR][2];
  for (int r = 0; r < MR; ++r) acc[r][0] = acc[r][1] = _mm512_setzero_ps();
  for (int64_t k = 0; k < K; ++k) {
    const __m512 b0 = _mm512_loadu_ps(P + k * kPanel), b1 = _mm512_loadu_ps(P + k * kPanel + 16);
    _mm_prefetch(reinterpret_cast<const char*>(P + (k + 8) * kPanel), _MM_HINT_T0);
    for (int r = 0; r < MR; ++r) {
      const __m512 a = _mm512_set1_ps(A[r * lda + k]);
      acc[r][0] = _mm512_fmadd_ps(a, b0, acc[r][0]);
      acc[r][1] = _mm512_fmadd_ps(a, b1, acc[r][1]);
    }
  }
  const __mmask16 m0 = ncols >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << ncols) - 1);
  const __mmask16 m1 = ncols >= 32 ? __mmask16(0xFFFF) : ncols > 16 ? __mmask16((1u << (ncols - 16)) - 1) : __mmask16(0);
  for (int r = 0; r < MR; ++r) {
    float* c = C + r * ldc;
    _mm512_mask_storeu_ps(c, m0, _mm512_add_ps(_mm512_maskz_loadu_ps(m0, c), acc[r][0]));
    _mm512_mask_storeu_ps(c + 16, m1, _mm512_add_ps(_mm512_maskz_loadu_ps(m1, c + 16), acc[r][1]));
  }
}

void panels(int64_t M, const float* A, int64_t lda, const PackedWeight& W, float* C, int64_t ldc, int64_t p0, int64_t p1) {
  constexpr int MR = 5;  // 10 accumulators; 25 slot rows per grasp = 5 blocks
  for (int64_t p = p0; p < p1; ++p) {
    const float* P = W.panels.data() + p * W.K * kPanel;
    const int64_t nc = std::min(kPanel, W.N - p * kPanel);
    int64_t i = 0;
    for (; i + MR <= M; i += MR) panel_rows<MR>(W.K, A + i * lda, lda, P, C + i * ldc + p * kPanel, ldc, nc);
    for (; i < M; ++i) panel_rows<1>(W.K, A + i * lda, lda, P, C + i * ldc + p * kPanel, ldc, nc);
  }
}
}  // namespace
#endif

void gemm_packed(int64_t M, const float* A, int64_t lda, const PackedWeight& W, float* C, int64_t ldc) {
  add_flops(uint64_t(2) * uint64_t(M) * uint64_t(W.N) * uint64_t(W.K));
#ifdef __AVX512F__
  const int64_t np = (W.N + kPanel - 1) / kPanel;
  const int pieces = (2.0 * double(M) * double(W.N) * double(W.K) >= 2e6 && np >= 2) ? std::min(2, num_threads()) : 1;
  if (pieces == 1) return panels(M, A, lda, W, C, ldc, 0, np);
  const int64_t step = (np + pieces - 1) / pieces;
#pragma omp parallel for num_threads(pieces) schedule(static, 1)
  for (int p = 0; p < pieces; ++p) panels(M, A, lda, W, C, ldc, p * step, std::min(np, (p + 1) * step));
#else
  (void)M, (void)A, (void)lda, (void)W, (void)C, (void)ldc;
  throw std::logic_error("gemm_packed: built without AVX-512");
#endif
}

bool packing_supported() {
#ifdef __AVX512F__
  return true;
#else
  return false;
#endif
}

}  // namespace kern
}  // namespace funco::nn
