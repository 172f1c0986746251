// Row-wise ops of networks: masked softmax / log-softmax and layer norm (over the last dim).
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "models/nn/kernels.hpp"
#include "models/nn/ops.hpp"

namespace funco::nn {

namespace {
Tensor expand_mask(const Tensor& mask, const Shape& shape, const char* op) {
  Shape bs = kern::broadcast_shapes(shape, mask.shape(), op);
  if (bs != shape)
    throw std::invalid_argument(std::string(op) + ": mask " + shape_str(mask.shape()) + " does not broadcast to " +
                                shape_str(shape));
  return kern::expand(mask, shape).contiguous();
}

// Softmax family along the last dim. log = false: y = softmax; log = true: y = log-softmax.
// Masked entries give 0 and receive no gradient; fully masked rows are all 0.
Var softmax_last(const Var& a, const Tensor& mask, bool logmode) {
  const char* name = logmode ? "log_softmax" : "softmax";
  OpTimer t(name);
  if (a.dim() < 1) throw std::invalid_argument(std::string(name) + ": scalar input");
  Tensor x = a.value().contiguous();
  Tensor m = mask.defined() ? expand_mask(mask, x.shape(), name) : Tensor();
  const int64_t L = x.size(-1), R = L ? x.numel() / L : 0;
  Tensor y = Tensor::empty(x.shape());
  const float* px = x.data();
  const float* pm = m.defined() ? m.data() : nullptr;
  float* py = y.data();
#pragma omp parallel for if (x.numel() >= (1 << 16)) num_threads(num_threads()) schedule(static)
  for (int64_t r = 0; r < R; ++r) {
    const float* xr = px + r * L;
    const float* mr = pm ? pm + r * L : nullptr;
    float* yr = py + r * L;
    float mx = -std::numeric_limits<float>::infinity();
    bool any = false;
    for (int64_t j = 0; j < L; ++j)
      if (!mr || mr[j] != 0.f) {
        mx = any ? std::max(mx, xr[j]) : xr[j];
        any = true;
        if (std::isnan(xr[j])) mx = xr[j];
      }
    if (!any) {
      for (int64_t j = 0; j < L; ++j) yr[j] = 0.f;
      continue;
    }
    // Vectorised exp through Eigen; masked entries are selected to 0 (never inf·0).
    Eigen::Map<const Eigen::ArrayXf> xa(xr, L);
    Eigen::Map<Eigen::ArrayXf> ya(yr, L);
    if (mr)
      ya = (Eigen::Map<const Eigen::ArrayXf>(mr, L) != 0.f).select((xa - mx).exp(), 0.f);
    else
      ya = (xa - mx).exp();
    const float s = ya.sum();
    if (logmode) {
      const float ls = std::log(s) + mx;
      if (mr)
        ya = (Eigen::Map<const Eigen::ArrayXf>(mr, L) != 0.f).select(xa - ls, 0.f);
      else
        ya = xa - ls;
    } else {
      ya *= 1.f / s;
    }
  }
  return make_result(name, y, {a}, [y, m, L, R, logmode](Node& n, const Tensor& g0) {
    Tensor g = g0.contiguous();
    Tensor gx = Tensor::empty(y.shape());
    const float *py = y.data(), *pg = g.data(), *pm = m.defined() ? m.data() : nullptr;
    float* po = gx.data();
#pragma omp parallel for if (y.numel() >= (1 << 16)) num_threads(num_threads()) schedule(static)
    for (int64_t r = 0; r < R; ++r) {
      const float *yr = py + r * L, *gr = pg + r * L, *mr = pm ? pm + r * L : nullptr;
      float* o = po + r * L;
      if (logmode) {  // gx = g − softmax·Σg over kept entries
        float sg = 0;
        for (int64_t j = 0; j < L; ++j)
          if (!mr || mr[j] != 0.f) sg += gr[j];
        for (int64_t j = 0; j < L; ++j) o[j] = (!mr || mr[j] != 0.f) ? gr[j] - std::exp(yr[j]) * sg : 0.f;
      } else {  // gx = y ⊙ (g − Σ g⊙y)
        float dot = 0;
        for (int64_t j = 0; j < L; ++j) dot += gr[j] * yr[j];
        for (int64_t j = 0; j < L; ++j) o[j] = yr[j] * (gr[j] - dot);
      }
    }
    n.acc(0, gx);
  });
}

Var softmax_dim(const Var& a, int64_t dim, const Tensor& mask, bool logmode) {
  const int64_t d = norm_dim(dim, a.dim(), logmode ? "log_softmax" : "softmax");
  if (d == a.dim() - 1) return softmax_last(a, mask, logmode);
  Tensor m = mask.defined() ? expand_mask(mask, a.shape(), logmode ? "log_softmax" : "softmax").transpose(d, -1) : Tensor();
  return transpose(softmax_last(transpose(a, d, -1), m, logmode), d, -1);
}
}  // namespace

Var softmax(const Var& a, int64_t dim, const Tensor& mask) { return softmax_dim(a, dim, mask, false); }
Var log_softmax(const Var& a, int64_t dim, const Tensor& mask) { return softmax_dim(a, dim, mask, true); }

// Σ_j f(j) over [0, n) in double with 8 independent partial sums (a fixed order: deterministic, and 8 adds in
// flight instead of one dependent chain).
template <class F>
static double sum8(int64_t n, F f) {
  double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int64_t j = 0;
  for (; j + 8 <= n; j += 8)
    for (int k = 0; k < 8; ++k) acc[k] += f(j + k);
  for (; j < n; ++j) acc[0] += f(j);
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

Var layer_norm(const Var& x, const Var& gamma, const Var& beta, float eps) {
  OpTimer t("layer_norm");
  if (x.dim() < 1 || gamma.dim() != 1 || beta.dim() != 1 || gamma.size(0) != x.size(-1) || beta.size(0) != x.size(-1))
    throw std::invalid_argument("layer_norm: input " + shape_str(x.shape()) + ", gamma " + shape_str(gamma.shape()) +
                                ", beta " + shape_str(beta.shape()) + " (gamma/beta must be [last dim])");
  Tensor xv = x.value().contiguous();
  Tensor gv = gamma.value().contiguous(), bv = beta.value().contiguous();
  const int64_t D = xv.size(-1), R = D ? xv.numel() / D : 0;
  Tensor y = Tensor::empty(xv.shape());
  Tensor xhat = Tensor::empty(xv.shape());
  Tensor rstd = Tensor::empty({R});
  const float *px = xv.data(), *pg = gv.data(), *pb = bv.data();
  float *py = y.data(), *ph = xhat.data(), *pr = rstd.data();
#pragma omp parallel for if (xv.numel() >= (1 << 15)) num_threads(num_threads()) schedule(static)
  for (int64_t r = 0; r < R; ++r) {
    const float* xr = px + r * D;
    const double mu = sum8(D, [&](int64_t j) { return double(xr[j]); }) / double(D);
    const double s2 = sum8(D, [&](int64_t j) { return (xr[j] - mu) * (xr[j] - mu); });
    const float rs = float(1.0 / std::sqrt(s2 / double(D) + eps));
    pr[r] = rs;
    for (int64_t j = 0; j < D; ++j) {
      float h = float(xr[j] - mu) * rs;
      ph[r * D + j] = h;
      py[r * D + j] = h * pg[j] + pb[j];
    }
  }
  return make_result("layer_norm", y, {x, gamma, beta}, [xhat, rstd, gv, D, R](Node& n, const Tensor& g0) {
    Tensor g = g0.contiguous();
    const float *pg = g.data(), *ph = xhat.data(), *pr = rstd.data(), *pw = gv.data();
    if (n.parent_needs(0)) {
      Tensor gx = Tensor::empty(xhat.shape());
      float* po = gx.data();
#pragma omp parallel for if (xhat.numel() >= (1 << 15)) num_threads(num_threads()) schedule(static)
      for (int64_t r = 0; r < R; ++r) {
        const float *gr = pg + r * D, *hr = ph + r * D;
        const double m1 = sum8(D, [&](int64_t j) { return double(gr[j] * pw[j]); });
        const double m2 = sum8(D, [&](int64_t j) { return double(gr[j] * pw[j]) * hr[j]; });
        const float a = float(m1 / D), b = float(m2 / D);
        for (int64_t j = 0; j < D; ++j) po[r * D + j] = pr[r] * (gr[j] * pw[j] - a - hr[j] * b);
      }
      n.acc(0, gx);
    }
    if (n.parent_needs(1) || n.parent_needs(2)) {
      std::vector<double> dg(size_t(D), 0.0), db(size_t(D), 0.0);
      for (int64_t r = 0; r < R; ++r)
        for (int64_t j = 0; j < D; ++j) {
          dg[size_t(j)] += double(pg[r * D + j]) * ph[r * D + j];
          db[size_t(j)] += pg[r * D + j];
        }
      Tensor tg = Tensor::empty({D}), tb = Tensor::empty({D});
      for (int64_t j = 0; j < D; ++j) {
        tg.data()[j] = float(dg[size_t(j)]);
        tb.data()[j] = float(db[size_t(j)]);
      }
      n.acc(1, tg);
      n.acc(2, tb);
    }
  });
}

}  // namespace funco::nn
