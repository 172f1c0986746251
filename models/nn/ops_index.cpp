// Index ops: gather, index_select, scatter_add, embedding, one_hot.
#include <cstring>
#include <stdexcept>

#include "models/nn/kernels.hpp"
#include "models/nn/ops.hpp"

namespace funco::nn {

namespace {
void check_range(const Index& idx, int64_t n, const char* op) {
  for (int64_t v : idx.data)
    if (v < 0 || v >= n)
      throw std::invalid_argument(std::string(op) + ": index " + std::to_string(v) + " out of range [0, " +
                                  std::to_string(n) + ")");
}

// out[o, j, i] = x[o, idx[o, j, i], i] (x: [outer, n, inner], idx/out: [outer, m, inner]).
Tensor gather_k(const Tensor& x0, int64_t d, const Index& idx) {
  Tensor x = x0.contiguous();
  kern::Split3 s = kern::split3(x.shape(), d);
  const int64_t m = idx.shape[size_t(d)];
  Tensor out = Tensor::empty(idx.shape);
  for (int64_t o = 0; o < s.outer; ++o)
    for (int64_t j = 0; j < m; ++j)
      for (int64_t i = 0; i < s.inner; ++i) {
        int64_t at = (o * m + j) * s.inner + i;
        out.data()[at] = x.data()[(o * s.n + idx.data[size_t(at)]) * s.inner + i];
      }
  return out;
}

// out[o, idx[o, j, i], i] += src[o, j, i], out shape = src shape with dim d of size n.
Tensor scatter_k(const Tensor& src0, int64_t d, const Index& idx, int64_t n) {
  Tensor src = src0.contiguous();
  kern::Split3 s = kern::split3(src.shape(), d);
  Shape os = src.shape();
  os[size_t(d)] = n;
  Tensor out = Tensor::zeros(os);
  for (int64_t o = 0; o < s.outer; ++o)
    for (int64_t j = 0; j < s.n; ++j)
      for (int64_t i = 0; i < s.inner; ++i) {
        int64_t at = (o * s.n + j) * s.inner + i;
        out.data()[(o * n + idx.data[size_t(at)]) * s.inner + i] += src.data()[at];
      }
  return out;
}

void check_index_shape(const Shape& xs, const Index& idx, int64_t d, const char* op) {
  bool ok = idx.shape.size() == xs.size();
  for (size_t i = 0; ok && i < xs.size(); ++i)
    if (int64_t(i) != d && idx.shape[i] != xs[i]) ok = false;
  if (!ok)
    throw std::invalid_argument(std::string(op) + ": index shape " + shape_str(idx.shape) + " must match " +
                                shape_str(xs) + " outside dim " + std::to_string(d));
}
}  // namespace

Var gather(const Var& a, int64_t dim, const Index& index) {
  OpTimer t("gather");
  const int64_t d = norm_dim(dim, a.dim(), "gather");
  check_index_shape(a.shape(), index, d, "gather");
  check_range(index, a.size(d), "gather");
  return make_result("gather", gather_k(a.value(), d, index), {a}, [d, index, n = a.size(d)](Node& nd, const Tensor& g) {
    nd.acc(0, scatter_k(g, d, index, n));
  });
}

Var index_select(const Var& a, int64_t dim, const Index& index) {
  OpTimer t("index_select");
  const int64_t d = norm_dim(dim, a.dim(), "index_select");
  if (index.shape.size() != 1)
    throw std::invalid_argument("index_select: index must be 1-D, got " + shape_str(index.shape));
  check_range(index, a.size(d), "index_select");
  Tensor x = a.value().contiguous();
  kern::Split3 s = kern::split3(x.shape(), d);
  const int64_t m = index.numel();
  Shape os = x.shape();
  os[size_t(d)] = m;
  Tensor out = Tensor::empty(os);
  for (int64_t o = 0; o < s.outer; ++o)
    for (int64_t j = 0; j < m; ++j)
      std::memcpy(out.data() + (o * m + j) * s.inner, x.data() + (o * s.n + index.data[size_t(j)]) * s.inner,
                  size_t(s.inner) * sizeof(float));
  return make_result("index_select", out, {a}, [d, index, sa = x.shape(), s, m](Node& nd, const Tensor& g0) {
    Tensor g = g0.contiguous();
    Tensor gx = Tensor::zeros(sa);
    for (int64_t o = 0; o < s.outer; ++o)
      for (int64_t j = 0; j < m; ++j) {
        float* dst = gx.data() + (o * s.n + index.data[size_t(j)]) * s.inner;
        const float* src = g.data() + (o * m + j) * s.inner;
        for (int64_t i = 0; i < s.inner; ++i) dst[i] += src[i];
      }
    nd.acc(0, gx);
  });
}

Var scatter_add(const Var& src, int64_t dim, const Index& index, int64_t dim_size) {
  OpTimer t("scatter_add");
  const int64_t d = norm_dim(dim, src.dim(), "scatter_add");
  if (index.shape != src.shape())
    throw std::invalid_argument("scatter_add: index shape " + shape_str(index.shape) + " must equal source shape " +
                                shape_str(src.shape()));
  check_range(index, dim_size, "scatter_add");
  return make_result("scatter_add", scatter_k(src.value(), d, index, dim_size), {src},
                     [d, index](Node& nd, const Tensor& g) { nd.acc(0, gather_k(g, d, index)); });
}

Var embedding(const Var& weight, const Index& index) {
  if (weight.dim() != 2) throw std::invalid_argument("embedding: weight must be [V, D], got " + shape_str(weight.shape()));
  Index flat(Shape{index.numel()}, index.data);
  Shape os = index.shape;
  os.push_back(weight.size(1));
  return reshape(index_select(weight, 0, flat), os);
}

Tensor one_hot(const Index& index, int64_t n) {
  check_range(index, n, "one_hot");
  Shape os = index.shape;
  os.push_back(n);
  Tensor out = Tensor::zeros(os);
  for (int64_t i = 0; i < index.numel(); ++i) out.data()[i * n + index.data[size_t(i)]] = 1.f;
  return out;
}

}  // namespace funco::nn
