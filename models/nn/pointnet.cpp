#include "models/nn/pointnet.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace funco::nn {

namespace {
void check_cloud(const Tensor& p, const char* op) {
  if (p.dim() != 2 || p.size(1) != 3)
    throw std::invalid_argument(std::string(op) + ": points must be [N, 3], got " + shape_str(p.shape()));
  if (p.size(0) < 1) throw std::invalid_argument(std::string(op) + ": empty point set");
  Tensor c = p.contiguous();
  for (int64_t i = 0; i < c.numel(); ++i)
    if (!std::isfinite(c.data()[i]))
      throw std::invalid_argument(std::string(op) + ": point " + std::to_string(i / 3) + " has a non-finite coordinate");
}
}  // namespace

Tensor canonical_order(const Tensor& points) {
  check_cloud(points, "canonical_order");
  Tensor p = points.contiguous();
  const float* d = p.data();
  std::vector<int64_t> order(size_t(p.size(0)));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [d](int64_t a, int64_t b) {
    return std::lexicographical_compare(d + 3 * a, d + 3 * a + 3, d + 3 * b, d + 3 * b + 3);
  });
  Tensor out = Tensor::empty(p.shape());
  for (size_t i = 0; i < order.size(); ++i) std::copy_n(d + 3 * order[i], 3, out.data() + 3 * i);
  return out;
}

NormalizedCloud normalize_cloud(const Tensor& points) {
  check_cloud(points, "normalize_cloud");
  Tensor p = points.contiguous();
  const int64_t n = p.size(0);
  double c[3] = {0, 0, 0};
  for (int64_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) c[k] += p.data()[3 * i + k];
  for (double& v : c) v /= double(n);
  double r2 = 0;
  for (int64_t i = 0; i < n; ++i) {
    double s = 0;
    for (int k = 0; k < 3; ++k) s += (p.data()[3 * i + k] - c[k]) * (p.data()[3 * i + k] - c[k]);
    r2 = std::max(r2, s);
  }
  const double r = std::sqrt(r2);
  if (!(r > 1e-12)) throw std::invalid_argument("normalize_cloud: all " + std::to_string(n) + " points coincide (zero scale)");
  NormalizedCloud out;
  out.points = Tensor::empty(p.shape());
  for (int64_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) out.points.data()[3 * i + k] = float((p.data()[3 * i + k] - c[k]) / r);
  out.origin = {float(c[0]), float(c[1]), float(c[2])};
  out.scale = float(r);
  return out;
}

namespace {
std::vector<int64_t> shared_dims(const SetAbstractionConfig& c) {
  if (c.mlp.empty()) throw std::invalid_argument("SetAbstraction: the shared MLP needs at least one layer");
  std::vector<int64_t> d{3};
  d.insert(d.end(), c.mlp.begin(), c.mlp.end());
  return d;
}
}  // namespace

SetAbstraction::SetAbstraction(const SetAbstractionConfig& cfg, Rng& rng)
    : cfg_(cfg), shared_(shared_dims(cfg), rng, Activation::ReLU, true), post_(cfg.mlp.back(), cfg.out, rng) {
  if (cfg.centres < 1 || cfg.group < 1 || cfg.out < 1 || !(cfg.local_scale > 0) || cfg.radius < 0)
    throw std::invalid_argument("SetAbstraction: centres, group, out and local_scale must be positive, radius >= 0");
  register_module("mlp", shared_);
  register_module("post", post_);
}

SetAbstraction::Output SetAbstraction::operator()(const Tensor& points0) const {
  if (points0.dim() != 3 || points0.size(2) != 3)
    throw std::invalid_argument("SetAbstraction: points must be [B, N, 3], got " + shape_str(points0.shape()));
  const int64_t B = points0.size(0), N = points0.size(1), M = cfg_.centres;
  if (N < M || (cfg_.radius == 0 && N < cfg_.group))
    throw std::invalid_argument("SetAbstraction: " + std::to_string(N) + " points are fewer than " + std::to_string(M) +
                                " centres or " + std::to_string(cfg_.group) + " group members");
  Tensor points = points0.contiguous();
  Index fps = farthest_point_sample(points, M);
  Output out;
  out.centres = Tensor::empty({B, M, 3});
  for (int64_t b = 0; b < B; ++b)
    for (int64_t m = 0; m < M; ++m)
      std::copy_n(points.data() + (b * N + fps.data[size_t(b * M + m)]) * 3, 3, out.centres.data() + (b * M + m) * 3);
  out.groups = cfg_.radius > 0 ? ball_query(out.centres, points, cfg_.radius, cfg_.group)
                               : knn(out.centres, points, cfg_.group);
  Var grouped = group_points(Var(points), out.groups);                 // [B, M, K, 3]
  Var rel = (grouped - Var(out.centres.unsqueeze(2))) * cfg_.local_scale;  // patch-local coordinates
  out.features = post_(max_pool(shared_(rel), 2));                     // [B, M, out]
  return out;
}

Var chamfer_distance(const Var& a0, const Var& b0) {
  const bool batched = a0.dim() == 3;
  if (!((a0.dim() == 2 || batched) && a0.dim() == b0.dim() && a0.size(-1) == 3 && b0.size(-1) == 3 &&
        (!batched || a0.size(0) == b0.size(0)) && a0.size(-2) > 0 && b0.size(-2) > 0))
    throw std::invalid_argument("chamfer_distance: expected [P, 3] and [N, 3] or [B, P, 3] and [B, N, 3], got " +
                                shape_str(a0.shape()) + " and " + shape_str(b0.shape()));
  Var a = batched ? a0 : unsqueeze(a0, 0), b = batched ? b0 : unsqueeze(b0, 0);
  // ‖a − b‖² = ‖a‖² + ‖b‖² − 2 a·b: one [B, P, N] GEMM instead of a [B, P, N, 3] difference tensor.
  Var aa = sum(square(a), {-1}, true);               // [B, P, 1]
  Var bb = unsqueeze(sum(square(b), {-1}), 1);       // [B, 1, N]
  Var d = aa + bb - 2.f * matmul(a, transpose(b, -1, -2));
  Var cd = mean(min(d, 2), {1}) + mean(min(d, 1), {1});  // [B]
  return batched ? cd : squeeze(cd, 0);
}

}  // namespace funco::nn
