#include "models/nn/ops_sdf.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "models/nn/kernels.hpp"

namespace funco::nn {

namespace {

// Value and gradient (world units) of the extended trilinear interpolant at p.
float lookup(const SdfView& g, const float* p, float* grad) {
  const int nx = g.dims[0], ny = g.dims[1];
  const double inv = 1.0 / g.voxel;
  double u[3], out[3], f[3];
  int i0[3];
  double out2 = 0;
  for (int a = 0; a < 3; ++a) {
    double hi = g.origin[size_t(a)] + g.voxel * (g.dims[size_t(a)] - 1);
    double x = p[a];
    double c = std::clamp(x, double(g.origin[size_t(a)]), hi);
    if (std::isnan(x)) c = x;  // NaN stays NaN instead of being clamped to a number
    out[a] = x - c;
    out2 += out[a] * out[a];
    u[a] = (c - g.origin[size_t(a)]) * inv;
    int k = std::isnan(u[a]) ? 0 : std::min(int(std::floor(u[a])), g.dims[size_t(a)] - 2);
    i0[a] = std::max(k, 0);
    f[a] = u[a] - i0[a];
  }
  auto at = [&](int dx, int dy, int dz) {
    return double(g.values[(i0[0] + dx) + size_t(nx) * ((i0[1] + dy) + size_t(ny) * (i0[2] + dz))]);
  };
  const double c000 = at(0, 0, 0), c100 = at(1, 0, 0), c010 = at(0, 1, 0), c110 = at(1, 1, 0);
  const double c001 = at(0, 0, 1), c101 = at(1, 0, 1), c011 = at(0, 1, 1), c111 = at(1, 1, 1);
  const double fx = f[0], fy = f[1], fz = f[2];
  // Interpolate along x, then y, then z.
  const double c00 = c000 + (c100 - c000) * fx, c10 = c010 + (c110 - c010) * fx;
  const double c01 = c001 + (c101 - c001) * fx, c11 = c011 + (c111 - c011) * fx;
  const double c0 = c00 + (c10 - c00) * fy, c1 = c01 + (c11 - c01) * fy;
  const double v = c0 + (c1 - c0) * fz;
  double d[3];
  d[0] = ((c100 - c000) * (1 - fy) + (c110 - c010) * fy) * (1 - fz) + ((c101 - c001) * (1 - fy) + (c111 - c011) * fy) * fz;
  d[1] = (c10 - c00) * (1 - fz) + (c11 - c01) * fz;
  d[2] = c1 - c0;
  const double dist = std::sqrt(out2);
  for (int a = 0; a < 3; ++a)
    grad[a] = out[a] != 0 ? float(out[a] / dist) : float(d[a] * inv);  // clamped axis: the box distance moves
  return float(v + dist);
}

void check_grid(const SdfView& g, size_t i) {
  if (!g.values || g.dims[0] < 2 || g.dims[1] < 2 || g.dims[2] < 2 || !(g.voxel > 0))
    throw std::invalid_argument("sdf_lookup: grid " + std::to_string(i) +
                                " needs values, at least 2 nodes per axis and a positive voxel size");
}

}  // namespace

Var sdf_lookup(const Var& points, const std::vector<SdfView>& grids) {
  OpTimer timer("sdf_lookup");
  if (points.dim() < 2 || points.size(-1) != 3)
    throw std::invalid_argument("sdf_lookup: points must be [B, ..., 3], got " + shape_str(points.shape()));
  const int64_t B = points.size(0);
  if (grids.empty() || (grids.size() != 1 && int64_t(grids.size()) != B))
    throw std::invalid_argument("sdf_lookup: need 1 or B = " + std::to_string(B) + " grids, got " +
                                std::to_string(grids.size()));
  for (size_t i = 0; i < grids.size(); ++i) check_grid(grids[i], i);
  Tensor P = points.value().contiguous();
  const int64_t n = P.numel() / 3, per = B ? n / B : 0;
  Shape os(P.shape().begin(), P.shape().end() - 1);
  Tensor out = Tensor::empty(os);
  Tensor dout = Tensor::empty(P.shape());
#pragma omp parallel for if (n >= 8192) num_threads(num_threads()) schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    const SdfView& g = grids.size() == 1 ? grids[0] : grids[size_t(i / per)];
    out.data()[i] = lookup(g, P.data() + 3 * i, dout.data() + 3 * i);
  }
  return make_field_result("sdf_lookup", out, points, dout);
}

}  // namespace funco::nn
