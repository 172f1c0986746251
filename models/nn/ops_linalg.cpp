// matmul (batched, broadcast, view-aware) and the fused linear layer op.
#include <stdexcept>

#include "models/nn/packed_weights.hpp"
#include "models/nn/kernels.hpp"
#include "models/nn/ops.hpp"

namespace funco::nn {

namespace {
// A batch of matrices read straight from a tensor view: the last two dims are the matrix,
// either row-major (trans = false) or column-major (trans = true) with leading dimension ld.
struct MatView {
  Tensor hold;  // keeps the data alive (a contiguous copy when the view was irregular)
  const float* p = nullptr;
  bool trans = false;
  int64_t ld = 0, rows = 0, cols = 0;
  Shape batch, bstrides;
};

MatView mat_view(const Tensor& t0, bool logical_t) {
  Tensor t = logical_t ? t0.transpose(-1, -2) : t0;
  MatView m;
  const int64_t nd = t.dim();
  m.rows = t.size(-2);
  m.cols = t.size(-1);
  int64_t sr = t.strides()[size_t(nd - 2)], sc = t.strides()[size_t(nd - 1)];
  if (m.cols == 1) sc = 1;
  if (m.rows == 1) sr = std::max<int64_t>(m.cols, 1);
  if (sc == 1 && sr >= m.cols) {
    m.trans = false;
    m.ld = std::max<int64_t>(sr, 1);
  } else {
    int64_t sr2 = m.rows == 1 ? 1 : t.strides()[size_t(nd - 2)];
    int64_t sc2 = m.cols == 1 ? std::max<int64_t>(m.rows, 1) : t.strides()[size_t(nd - 1)];
    if (sr2 == 1 && sc2 >= m.rows) {
      m.trans = true;
      m.ld = std::max<int64_t>(sc2, 1);
    } else {
      t = t.contiguous();
      m.trans = false;
      m.ld = std::max<int64_t>(m.cols, 1);
    }
  }
  m.hold = t;
  m.p = t.data();
  m.batch.assign(t.shape().begin(), t.shape().end() - 2);
  m.bstrides.assign(t.strides().begin(), t.strides().end() - 2);
  return m;
}

// C = op(A)·op(B) for tensors (logical transposes ta/tb of the last two dims), broadcasting batches.
Tensor bmm(const Tensor& A, bool ta, const Tensor& B, bool tb, const char* op) {
  if (A.dim() < 2 || B.dim() < 2)
    throw std::invalid_argument(std::string(op) + ": operands must be at least 2-D, got " + shape_str(A.shape()) +
                                " and " + shape_str(B.shape()));
  MatView a = mat_view(A, ta), b = mat_view(B, tb);
  if (a.cols != b.rows)
    throw std::invalid_argument(std::string(op) + ": inner dimensions differ: " + shape_str(A.shape()) +
                                (ta ? "ᵀ" : "") + " · " + shape_str(B.shape()) + (tb ? "ᵀ" : ""));
  const int64_t M = a.rows, K = a.cols, N = b.cols;
  // Fold A's batch into rows when B is a single matrix and A's rows are evenly spaced across the batch.
  if (b.batch.empty() && !a.trans) {
    bool regular = true;
    int64_t expect = a.ld * M;
    for (int64_t i = int64_t(a.batch.size()) - 1; i >= 0; --i) {
      if (a.batch[size_t(i)] != 1 && a.bstrides[size_t(i)] != expect) regular = false;
      expect *= a.batch[size_t(i)];
    }
    if (regular) {
      int64_t P = numel_of(a.batch);
      Shape os = a.batch;
      os.push_back(M);
      os.push_back(N);
      Tensor out = Tensor::empty(os);
      kern::gemm(false, b.trans, P * M, N, K, 1.f, a.p, a.ld, b.p, b.ld, 0.f, out.data(), N);
      return out;
    }
  }
  Shape bs;
  {
    Shape x = a.batch, y = b.batch;
    bs = kern::broadcast_shapes(x, y, op);
  }
  Shape os = bs;
  os.push_back(M);
  os.push_back(N);
  Tensor out = Tensor::empty(os);
  const int64_t nb = numel_of(bs), nbd = int64_t(bs.size());
  auto bstr = [&](const MatView& m) {  // batch strides aligned to bs, 0 where broadcast
    Shape st(size_t(nbd), 0);
    for (size_t i = 0; i < m.batch.size(); ++i) {
      size_t o = size_t(nbd) - m.batch.size() + i;
      st[o] = m.batch[i] == 1 ? 0 : m.bstrides[i];
    }
    return st;
  };
  Shape sa = bstr(a), sb = bstr(b);
  if (nb == 1) {
    kern::gemm(a.trans, b.trans, M, N, K, 1.f, a.p, a.ld, b.p, b.ld, 0.f, out.data(), N);
    return out;
  }
  float* po = out.data();
#pragma omp parallel for num_threads(num_threads()) schedule(static) if (2.0 * M * N * K * nb > 1e5)
  for (int64_t i = 0; i < nb; ++i) {
    int64_t rem = i, oa = 0, ob = 0;
    for (int64_t d = nbd - 1; d >= 0; --d) {
      int64_t idx = rem % bs[size_t(d)];
      rem /= bs[size_t(d)];
      oa += idx * sa[size_t(d)];
      ob += idx * sb[size_t(d)];
    }
    kern::gemm_st(a.trans, b.trans, M, N, K, 1.f, a.p + oa, a.ld, b.p + ob, b.ld, 0.f, po + i * M * N, N);
  }
  return out;
}
}  // namespace

Var matmul(const Var& a, const Var& b) {
  OpTimer t("matmul");
  Tensor av = a.value(), bv = b.value();
  Tensor out = bmm(av, false, bv, false, "matmul");
  return make_result("matmul", out, {a, b}, [av, bv](Node& n, const Tensor& g) {
    if (n.parent_needs(0)) n.acc(0, kern::sum_to(bmm(g, false, bv, true, "matmul.bwd"), av.shape()));
    if (n.parent_needs(1)) {
      if (bv.dim() == 2) {  // dB = Σ_batch Aᵀ·G as one GEMM over the flattened rows
        Tensor a2 = av.reshape({-1, av.size(-1)}), g2 = g.reshape({-1, g.size(-1)});
        n.acc(1, bmm(a2, true, g2, false, "matmul.bwd"));
      } else {
        n.acc(1, kern::sum_to(bmm(av, true, g, false, "matmul.bwd"), bv.shape()));
      }
    }
  });
}

Var linear(const Var& x, const Var& W, const Var& b) {
  OpTimer t("linear");
  if (W.dim() != 2 || x.dim() < 1 || x.size(-1) != W.size(1) || (b.defined() && (b.dim() != 1 || b.size(0) != W.size(0))))
    throw std::invalid_argument("linear: input " + shape_str(x.shape()) + ", weight " + shape_str(W.shape()) +
                                ", bias " + (b.defined() ? shape_str(b.shape()) : "none") +
                                " (expected [..., in], [out, in], [out])");
  const int64_t in = W.size(1), outd = W.size(0);
  Tensor xv = x.value().contiguous(), wv = W.value().contiguous();
  const int64_t P = xv.numel() / std::max<int64_t>(in, 1);
  Shape os = x.shape();
  os.back() = outd;
  Tensor y = Tensor::empty(os);
  if (b.defined()) {
    Tensor bv = b.value().contiguous();  // held: the pointer must outlive the copy loop
    const float* pb = bv.data();
    for (int64_t r = 0; r < P; ++r) std::copy(pb, pb + outd, y.data() + r * outd);
  } else {
    y.fill_(0.f);
  }
  // A parameter weight while a PackedWeights cache is in use: multiply with its packed copy.
  const kern::PackedWeight* packed = outd >= 8 ? PackedWeights::lookup(W) : nullptr;
  if (packed)
    kern::gemm_packed(P, xv.data(), in, *packed, y.data(), outd);
  else
    kern::gemm(false, true, P, outd, in, 1.f, xv.data(), in, wv.data(), in, 1.f, y.data(), outd);
  std::vector<Var> inputs{x, W};
  if (b.defined()) inputs.push_back(b);
  return make_result("linear", y, inputs, [xv, wv, P, in, outd, has_b = b.defined()](Node& n, const Tensor& g0) {
    Tensor g = g0.contiguous();
    if (n.parent_needs(0)) {
      Tensor gx = Tensor::empty(xv.shape());
      kern::gemm(false, false, P, in, outd, 1.f, g.data(), outd, wv.data(), in, 0.f, gx.data(), in);
      n.acc(0, gx);
    }
    if (n.parent_needs(1)) {
      Tensor gw = Tensor::empty(wv.shape());
      kern::gemm(true, false, outd, in, P, 1.f, g.data(), outd, xv.data(), in, 0.f, gw.data(), in);
      n.acc(1, gw);
    }
    if (has_b && n.parent_needs(2)) n.acc(2, kern::sum_to(g.reshape({P, outd}), {outd}));
  });
}

}  // namespace funco::nn
