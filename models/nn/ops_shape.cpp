// View ops (reshape, permute, slice, …), concat/stack and reductions.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "models/nn/kernels.hpp"
#include "models/nn/ops.hpp"

namespace funco::nn {

Var reshape(const Var& a, const Shape& shape) {
  return make_result("reshape", a.value().reshape(shape), {a},
                     [sa = a.shape()](Node& n, const Tensor& g) { n.acc(0, g.reshape(sa)); });
}

Var permute(const Var& a, const std::vector<int64_t>& perm) {
  Tensor v = a.value().permute(perm);
  std::vector<int64_t> inv(perm.size());
  for (size_t i = 0; i < perm.size(); ++i) inv[size_t(norm_dim(perm[i], a.dim(), "permute"))] = int64_t(i);
  return make_result("permute", v, {a}, [inv](Node& n, const Tensor& g) { n.acc(0, g.permute(inv)); });
}

Var transpose(const Var& a, int64_t d0, int64_t d1) {
  std::vector<int64_t> perm(size_t(a.dim()));
  std::iota(perm.begin(), perm.end(), 0);
  std::swap(perm[size_t(norm_dim(d0, a.dim(), "transpose"))], perm[size_t(norm_dim(d1, a.dim(), "transpose"))]);
  return permute(a, perm);
}

Var slice(const Var& a, int64_t dim, int64_t start, int64_t end) {
  int64_t d = norm_dim(dim, a.dim(), "slice");
  Tensor v = a.value().slice(d, start, end);
  if (start < 0) start += a.size(d);
  return make_result("slice", v, {a}, [d, start, sa = a.shape()](Node& n, const Tensor& g) {
    Tensor gx = Tensor::zeros(sa);
    // Copy g into its region of gx.
    kern::Split3 s = kern::split3(sa, d);
    Tensor gc = g.contiguous();
    const int64_t m = g.size(d);
    for (int64_t o = 0; o < s.outer; ++o)
      std::memcpy(gx.data() + (o * s.n + start) * s.inner, gc.data() + o * m * s.inner,
                  size_t(m * s.inner) * sizeof(float));
    n.acc(0, gx);
  });
}

Var unsqueeze(const Var& a, int64_t dim) {
  return make_result("unsqueeze", a.value().unsqueeze(dim), {a},
                     [sa = a.shape()](Node& n, const Tensor& g) { n.acc(0, g.reshape(sa)); });
}

Var squeeze(const Var& a, int64_t dim) {
  return make_result("squeeze", a.value().squeeze(dim), {a},
                     [sa = a.shape()](Node& n, const Tensor& g) { n.acc(0, g.reshape(sa)); });
}

Var concat(const std::vector<Var>& xs, int64_t dim) {
  OpTimer t("concat");
  if (xs.empty()) throw std::invalid_argument("concat: no inputs");
  const int64_t d = norm_dim(dim, xs[0].dim(), "concat");
  Shape os = xs[0].shape();
  os[size_t(d)] = 0;
  for (auto& x : xs) {
    Shape s = x.shape();
    if (int64_t(s.size()) != int64_t(os.size()))
      throw std::invalid_argument("concat: " + shape_str(xs[0].shape()) + " vs " + shape_str(s));
    for (size_t i = 0; i < s.size(); ++i)
      if (int64_t(i) != d && s[i] != os[i])
        throw std::invalid_argument("concat: shapes " + shape_str(xs[0].shape()) + " and " + shape_str(s) +
                                    " differ outside dim " + std::to_string(d));
    os[size_t(d)] += s[size_t(d)];
  }
  Tensor out = Tensor::empty(os);
  kern::Split3 so = kern::split3(os, d);
  std::vector<int64_t> sizes;
  int64_t off = 0;
  for (auto& x : xs) {
    Tensor xc = x.value().contiguous();
    const int64_t m = x.size(d);
    for (int64_t o = 0; o < so.outer; ++o)
      std::memcpy(out.data() + (o * so.n + off) * so.inner, xc.data() + o * m * so.inner,
                  size_t(m * so.inner) * sizeof(float));
    sizes.push_back(m);
    off += m;
  }
  return make_result("concat", out, xs, [d, sizes](Node& n, const Tensor& g) {
    int64_t off = 0;
    for (size_t i = 0; i < sizes.size(); ++i) {
      if (n.parent_needs(i)) n.acc(i, g.slice(d, off, off + sizes[i]).contiguous());
      off += sizes[i];
    }
  });
}

Var stack(const std::vector<Var>& xs, int64_t dim) {
  if (xs.empty()) throw std::invalid_argument("stack: no inputs");
  std::vector<Var> us;
  int64_t d = norm_dim(dim, xs[0].dim() + 1, "stack");
  for (auto& x : xs) {
    if (x.shape() != xs[0].shape())
      throw std::invalid_argument("stack: shapes " + shape_str(xs[0].shape()) + " and " + shape_str(x.shape()) + " differ");
    us.push_back(unsqueeze(x, d));
  }
  return concat(us, d);
}

// ---- reductions ----
namespace {
std::vector<int64_t> norm_dims(std::vector<int64_t> dims, int64_t nd, const char* op) {
  if (dims.empty()) {
    dims.resize(size_t(nd));
    std::iota(dims.begin(), dims.end(), 0);
  }
  for (auto& d : dims) d = norm_dim(d, nd, op);
  std::sort(dims.begin(), dims.end());
  if (std::adjacent_find(dims.begin(), dims.end()) != dims.end()) throw std::invalid_argument(std::string(op) + ": repeated dim");
  return dims;
}
Shape reduced_shape(const Shape& s, const std::vector<int64_t>& dims, bool keepdim) {
  Shape r;
  for (int64_t i = 0; i < int64_t(s.size()); ++i) {
    bool red = std::binary_search(dims.begin(), dims.end(), i);
    if (!red) r.push_back(s[size_t(i)]);
    else if (keepdim) r.push_back(1);
  }
  return r;
}
}  // namespace

Var sum(const Var& a) { return sum(a, {}, false); }

Var sum(const Var& a, std::vector<int64_t> dims, bool keepdim) {
  OpTimer t("sum");
  dims = norm_dims(std::move(dims), a.dim(), "sum");
  Tensor v = a.value();
  if (dims.size() == size_t(a.dim())) {
    Tensor c = v.contiguous();
    double s = 0;
    for (int64_t i = 0; i < c.numel(); ++i) s += c.data()[i];
    v = Tensor::full(reduced_shape(a.shape(), dims, true), float(s));
  } else {
    for (int64_t d : dims) v = kern::sum_dim(v, d);
  }
  Shape keep = v.shape();
  v = v.reshape(reduced_shape(a.shape(), dims, keepdim));
  return make_result("sum", v, {a}, [keep, sa = a.shape()](Node& n, const Tensor& g) {
    n.acc(0, kern::expand(g.reshape(keep), sa));
  });
}

Var mean(const Var& a) { return mean(a, {}, false); }
Var mean(const Var& a, std::vector<int64_t> dims, bool keepdim) {
  dims = norm_dims(std::move(dims), a.dim(), "mean");
  int64_t cnt = 1;
  for (int64_t d : dims) cnt *= a.size(d);
  return mul_scalar(sum(a, dims, keepdim), 1.f / float(std::max<int64_t>(cnt, 1)));
}

namespace {
// Max (sign=+1) or min (sign=-1) over one dim with optional mask; records argmax for backward.
Var extreme(const char* name, const Var& a, int64_t dim, bool keepdim, float sign, const Tensor& mask) {
  OpTimer t(name);
  const int64_t d = norm_dim(dim, a.dim(), name);
  Tensor x = a.value().contiguous();
  Tensor m;
  if (mask.defined()) {
    Shape bs = kern::broadcast_shapes(x.shape(), mask.shape(), name);
    if (bs != x.shape())
      throw std::invalid_argument(std::string(name) + ": mask " + shape_str(mask.shape()) + " does not broadcast to " +
                                  shape_str(x.shape()));
    m = kern::expand(mask, x.shape()).contiguous();
  }
  if (x.size(d) == 0) throw std::invalid_argument(std::string(name) + ": empty dim " + std::to_string(d));
  kern::Split3 s = kern::split3(x.shape(), d);
  Shape ks = x.shape();
  ks[size_t(d)] = 1;
  Tensor out = Tensor::empty(ks);
  auto arg = std::make_shared<std::vector<int64_t>>(size_t(s.outer * s.inner));
  const float* px = x.data();
  const float* pm = m.defined() ? m.data() : nullptr;
#pragma omp parallel for if (x.numel() >= (1 << 16)) num_threads(num_threads()) schedule(static)
  for (int64_t o = 0; o < s.outer; ++o)
    for (int64_t i = 0; i < s.inner; ++i) {
      int64_t best = -1;
      float bv = 0;
      bool nan = false;
      for (int64_t k = 0; k < s.n; ++k) {
        int64_t at = (o * s.n + k) * s.inner + i;
        if (pm && pm[at] == 0.f) continue;
        float v = sign * px[at];
        if (std::isnan(v)) {  // NaN propagates, like every other op
          best = k;
          bv = v;
          nan = true;
          break;
        }
        if (best < 0 || v > bv) {
          best = k;
          bv = v;
        }
      }
      (*arg)[size_t(o * s.inner + i)] = best;
      out.data()[o * s.inner + i] = best < 0 ? 0.f : (nan ? bv : sign * bv);
    }
  Shape os = reduced_shape(x.shape(), {d}, keepdim);
  return make_result(name, out.reshape(os), {a}, [arg, s, sa = x.shape()](Node& n, const Tensor& g) {
    Tensor gc = g.contiguous();
    Tensor gx = Tensor::zeros(sa);
    for (int64_t o = 0; o < s.outer; ++o)
      for (int64_t i = 0; i < s.inner; ++i) {
        int64_t k = (*arg)[size_t(o * s.inner + i)];
        if (k >= 0) gx.data()[(o * s.n + k) * s.inner + i] += gc.data()[o * s.inner + i];
      }
    n.acc(0, gx);
  });
}
}  // namespace

Var max(const Var& a, int64_t dim, bool keepdim) { return extreme("max", a, dim, keepdim, 1.f, Tensor()); }
Var min(const Var& a, int64_t dim, bool keepdim) { return extreme("min", a, dim, keepdim, -1.f, Tensor()); }
Var max_pool(const Var& a, int64_t dim, const Tensor& mask) { return extreme("max_pool", a, dim, false, 1.f, mask); }

}  // namespace funco::nn
