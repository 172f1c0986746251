#include "models/nn/kernels.hpp"

#include <omp.h>

#include <Eigen/Core>
#include <atomic>
#include <cstring>
#include <mutex>
#include <stdexcept>

namespace funco::nn {

// ---- threads / counters / profiler ----
namespace {
std::atomic<int> g_threads{0};
std::atomic<uint64_t> g_flops{0};
std::atomic<bool> g_profiling{false};
std::mutex g_prof_mu;
std::map<std::string, OpProfile>& prof_map() {
  static std::map<std::string, OpProfile> m;
  return m;
}
}  // namespace

void set_num_threads(int n) { g_threads = n; }
int num_threads() {
  int n = g_threads.load(std::memory_order_relaxed);
  return n > 0 ? n : omp_get_num_procs();
}
uint64_t flop_count() { return g_flops.load(); }
void reset_flop_count() { g_flops = 0; }
void add_flops(uint64_t f) { g_flops.fetch_add(f, std::memory_order_relaxed); }

void set_profiling(bool on) { g_profiling = on; }
bool profiling() { return g_profiling.load(std::memory_order_relaxed); }
std::map<std::string, OpProfile> profile_snapshot() {
  std::lock_guard l(g_prof_mu);
  return prof_map();
}
void profile_reset() {
  std::lock_guard l(g_prof_mu);
  prof_map().clear();
}
void profile_add(const char* name, double s, bool backward) {
  std::lock_guard l(g_prof_mu);
  auto& p = prof_map()[backward ? std::string(name) + ".bwd" : std::string(name)];
  p.seconds += s;
  p.calls += 1;
}

namespace kern {

// ---- GEMM ----
namespace {
// Single-threaded GEMM (C += alpha·op(A)·op(B)) through Eigen's packed kernel directly, so Eigen's own
// OpenMP layer never runs: the engine decides the partition itself.
void gemm_serial(bool ta, bool tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                 const float* B, int64_t ldb, float* C, int64_t ldc) {
  using namespace Eigen;
  using namespace Eigen::internal;
  if (M == 0 || N == 0 || K == 0) return;
  if (M * N * K <= 4096) {  // tiny products: packing overhead dominates
    for (int64_t i = 0; i < M; ++i)
      for (int64_t j = 0; j < N; ++j) {
        float s = 0;
        for (int64_t k = 0; k < K; ++k) s += (ta ? A[k * lda + i] : A[i * lda + k]) * (tb ? B[j * ldb + k] : B[k * ldb + j]);
        C[i * ldc + j] += alpha * s;
      }
    return;
  }
  gemm_blocking_space<RowMajor, float, float, Dynamic, Dynamic, Dynamic> blocking(M, N, K, 1, true);
  using I = Eigen::Index;
  if (!ta && !tb)
    general_matrix_matrix_product<I, float, RowMajor, false, float, RowMajor, false, RowMajor, 1>::run(
        M, N, K, A, lda, B, ldb, C, 1, ldc, alpha, blocking);
  else if (ta && !tb)
    general_matrix_matrix_product<I, float, ColMajor, false, float, RowMajor, false, RowMajor, 1>::run(
        M, N, K, A, lda, B, ldb, C, 1, ldc, alpha, blocking);
  else if (!ta && tb)
    general_matrix_matrix_product<I, float, RowMajor, false, float, ColMajor, false, RowMajor, 1>::run(
        M, N, K, A, lda, B, ldb, C, 1, ldc, alpha, blocking);
  else
    general_matrix_matrix_product<I, float, ColMajor, false, float, ColMajor, false, RowMajor, 1>::run(
        M, N, K, A, lda, B, ldb, C, 1, ldc, alpha, blocking);
}
}  // namespace

namespace {
void scale_c(int64_t M, int64_t N, float beta, float* C, int64_t ldc) {
  if (beta != 1.f)
    for (int64_t i = 0; i < M; ++i) {
      float* c = C + i * ldc;
      if (beta == 0.f)
        std::memset(c, 0, size_t(N) * sizeof(float));
      else
        for (int64_t j = 0; j < N; ++j) c[j] *= beta;
    }
}
}  // namespace

void gemm_st(bool ta, bool tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
             const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  scale_c(M, N, beta, C, ldc);
  add_flops(uint64_t(2) * uint64_t(M) * uint64_t(N) * uint64_t(K));
  gemm_serial(ta, tb, M, N, K, alpha, A, lda, B, ldb, C, ldc);
}

void gemm(bool ta, bool tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
          const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  scale_c(M, N, beta, C, ldc);
  add_flops(uint64_t(2) * uint64_t(M) * uint64_t(N) * uint64_t(K));
  // Partition the output into a shape-determined number of blocks (rows if tall enough, else
  // columns); threads only decide who computes which block, never the arithmetic.
  const double work = 2.0 * double(M) * double(N) * double(K);
  int pieces = work >= 2e6 ? 2 : 1;
  bool split_rows = M >= 128 || M >= N;
  int64_t extent = split_rows ? M : N;
  if (extent < 32) pieces = 1;
  if (pieces == 1) {
    gemm_serial(ta, tb, M, N, K, alpha, A, lda, B, ldb, C, ldc);
    return;
  }
  int64_t step = ((extent + pieces - 1) / pieces + 15) / 16 * 16;
#pragma omp parallel for num_threads(std::min(pieces, num_threads())) schedule(static, 1)
  for (int p = 0; p < pieces; ++p) {
    int64_t b = p * step, e = std::min(extent, b + step);
    if (b >= e) continue;
    if (split_rows) {
      const float* Ap = ta ? A + b : A + b * lda;
      gemm_serial(ta, tb, e - b, N, K, alpha, Ap, lda, B, ldb, C + b * ldc, ldc);
    } else {
      const float* Bp = tb ? B + b * ldb : B + b;
      gemm_serial(ta, tb, M, e - b, K, alpha, A, lda, Bp, ldb, C + b, ldc);
    }
  }
}

// ---- broadcasting ----
Shape broadcast_shapes(const Shape& a, const Shape& b, const char* op) {
  size_t n = std::max(a.size(), b.size());
  Shape out(n);
  for (size_t i = 0; i < n; ++i) {
    int64_t da = i < n - a.size() ? 1 : a[i - (n - a.size())];
    int64_t db = i < n - b.size() ? 1 : b[i - (n - b.size())];
    if (da != db && da != 1 && db != 1)
      throw std::invalid_argument(std::string(op) + ": shapes " + shape_str(a) + " and " + shape_str(b) +
                                  " cannot be broadcast");
    out[i] = da == 1 ? db : da;
  }
  return out;
}

Shape broadcast_strides(const Tensor& t, const Shape& out) {
  size_t n = out.size(), k = t.shape().size();
  Shape st(n, 0);
  for (size_t i = 0; i < k; ++i) {
    size_t o = n - k + i;
    st[o] = t.shape()[i] == 1 ? 0 : t.strides()[i];
  }
  return st;
}

namespace {
template <class F>
void bin_apply(F f, const Tensor& a, const Tensor& b, Tensor& out) {
  const int64_t n = out.numel();
  const float* pa = a.data();
  const float* pb = b.data();
  float* po = out.data();
  const bool par = n >= (1 << 16);
  if (a.shape() == b.shape() && a.is_contiguous() && b.is_contiguous()) {
#pragma omp parallel for if (par) num_threads(num_threads()) schedule(static)
    for (int64_t i = 0; i < n; ++i) po[i] = f(pa[i], pb[i]);
    return;
  }
  if (b.numel() == 1 && a.is_contiguous() && a.shape() == out.shape()) {
    float s = *pb;
#pragma omp parallel for if (par) num_threads(num_threads()) schedule(static)
    for (int64_t i = 0; i < n; ++i) po[i] = f(pa[i], s);
    return;
  }
  const Shape& os = out.shape();
  const int64_t nd = int64_t(os.size());
  Shape sa = broadcast_strides(a, os), sb = broadcast_strides(b, os);
  const int64_t inner = nd ? os[nd - 1] : 1;
  const int64_t ia = nd ? sa[nd - 1] : 0, ib = nd ? sb[nd - 1] : 0;
  const int64_t outer = inner ? n / inner : 0;
#pragma omp parallel for if (par) num_threads(num_threads()) schedule(static)
  for (int64_t o = 0; o < outer; ++o) {
    int64_t rem = o, offa = 0, offb = 0;
    for (int64_t d = nd - 2; d >= 0; --d) {
      int64_t idx = rem % os[d];
      rem /= os[d];
      offa += idx * sa[d];
      offb += idx * sb[d];
    }
    const float* xa = pa + offa;
    const float* xb = pb + offb;
    float* y = po + o * inner;
    if (ia == 1 && ib == 1)
      for (int64_t j = 0; j < inner; ++j) y[j] = f(xa[j], xb[j]);
    else if (ia == 1 && ib == 0)
      for (int64_t j = 0; j < inner; ++j) y[j] = f(xa[j], *xb);
    else if (ia == 0 && ib == 1)
      for (int64_t j = 0; j < inner; ++j) y[j] = f(*xa, xb[j]);
    else
      for (int64_t j = 0; j < inner; ++j) y[j] = f(xa[j * ia], xb[j * ib]);
  }
}
}  // namespace

Tensor binary(BinOp op, const Tensor& a, const Tensor& b, const char* name) {
  Tensor out = Tensor::empty(broadcast_shapes(a.shape(), b.shape(), name));
  switch (op) {
    case BinOp::Add: bin_apply([](float x, float y) { return x + y; }, a, b, out); break;
    case BinOp::Sub: bin_apply([](float x, float y) { return x - y; }, a, b, out); break;
    case BinOp::Mul: bin_apply([](float x, float y) { return x * y; }, a, b, out); break;
    case BinOp::Div: bin_apply([](float x, float y) { return x / y; }, a, b, out); break;
  }
  return out;
}

Tensor expand(const Tensor& t, const Shape& shape) {
  if (t.shape() == shape) return t;
  Shape bs = broadcast_shapes(t.shape(), shape, "expand");
  if (bs != shape) throw std::invalid_argument("expand: cannot expand " + shape_str(t.shape()) + " to " + shape_str(shape));
  Tensor zero = Tensor::zeros({});
  Tensor out = Tensor::empty(shape);
  bin_apply([](float x, float) { return x; }, t, zero, out);
  return out;
}

Tensor sum_to(const Tensor& g, const Shape& shape) {
  if (g.shape() == shape) return g;
  Tensor gc = g.contiguous();
  const Shape& gs = gc.shape();
  const int64_t nd = int64_t(gs.size());
  if (int64_t(shape.size()) > nd) throw std::invalid_argument("sum_to: target " + shape_str(shape) + " larger than " + shape_str(gs));
  // Target strides aligned to g's dims, 0 where summed.
  Shape ts(nd, 0);
  {
    int64_t acc = 1;
    for (int64_t i = int64_t(shape.size()) - 1; i >= 0; --i) {
      int64_t o = nd - int64_t(shape.size()) + i;
      if (shape[i] != 1 && shape[i] != gs[o])
        throw std::invalid_argument("sum_to: cannot reduce " + shape_str(gs) + " to " + shape_str(shape));
      ts[o] = shape[i] == 1 ? 0 : acc;
      acc *= shape[i];
    }
  }
  const int64_t tn = numel_of(shape);
  std::vector<double> acc(size_t(tn), 0.0);
  const int64_t inner = nd ? gs[nd - 1] : 1, it = nd ? ts[nd - 1] : 0;
  const int64_t outer = inner ? gc.numel() / inner : 0;
  const float* p = gc.data();
  std::vector<int64_t> idx(size_t(std::max<int64_t>(nd, 1)), 0);
  for (int64_t o = 0; o < outer; ++o) {
    int64_t off = 0;
    for (int64_t d = 0; d < nd - 1; ++d) off += idx[d] * ts[d];
    const float* row = p + o * inner;
    if (it == 1) {
      double* a = acc.data() + off;
      for (int64_t j = 0; j < inner; ++j) a[j] += row[j];
    } else {
      double s = 0;
      for (int64_t j = 0; j < inner; ++j) s += row[j];
      acc[size_t(off)] += s;
    }
    for (int64_t d = nd - 2; d >= 0; --d) {
      if (++idx[d] < gs[d]) break;
      idx[d] = 0;
    }
  }
  Tensor out = Tensor::empty(shape);
  for (int64_t i = 0; i < tn; ++i) out.data()[i] = float(acc[size_t(i)]);
  return out;
}

void add_inplace(Tensor& a, const Tensor& b) {
  if (a.shape() != b.shape()) throw std::invalid_argument("add_inplace: " + shape_str(a.shape()) + " vs " + shape_str(b.shape()));
  Tensor bc = b.contiguous();
  float* pa = a.data();
  const float* pb = bc.data();
  const int64_t n = a.numel();
  for (int64_t i = 0; i < n; ++i) pa[i] += pb[i];
}

Tensor scale(const Tensor& a, float s) {
  Tensor ac = a.contiguous();
  Tensor out = Tensor::empty(a.shape());
  const float* p = ac.data();
  float* o = out.data();
  for (int64_t i = 0; i < a.numel(); ++i) o[i] = p[i] * s;
  return out;
}

Split3 split3(const Shape& s, int64_t d) {
  Split3 r{1, s[d], 1};
  for (int64_t i = 0; i < d; ++i) r.outer *= s[i];
  for (int64_t i = d + 1; i < int64_t(s.size()); ++i) r.inner *= s[i];
  return r;
}

Tensor sum_dim(const Tensor& x, int64_t d) {
  Tensor xc = x.contiguous();
  Split3 s = split3(xc.shape(), d);
  Shape os = xc.shape();
  os[d] = 1;
  Tensor out = Tensor::empty(os);
  const float* p = xc.data();
  float* o = out.data();
  std::vector<double> acc(size_t(s.inner));
  for (int64_t a = 0; a < s.outer; ++a) {
    std::fill(acc.begin(), acc.end(), 0.0);
    for (int64_t k = 0; k < s.n; ++k) {
      const float* row = p + (a * s.n + k) * s.inner;
      for (int64_t i = 0; i < s.inner; ++i) acc[size_t(i)] += row[i];
    }
    for (int64_t i = 0; i < s.inner; ++i) o[a * s.inner + i] = float(acc[size_t(i)]);
  }
  return out;
}

}  // namespace kern
}  // namespace funco::nn
