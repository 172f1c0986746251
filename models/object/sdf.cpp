#include "models/object/sdf.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "models/object/exact.hpp"
#include "models/mesh/mesh.hpp"
#include "pipeline/core/parallel.hpp"

namespace funco::object {

SdfGrid::SdfGrid(Eigen::Vector3d origin, double voxel, std::array<int, 3> dims, std::vector<float> values)
    : origin_(origin), voxel_(voxel), dims_(dims), values_(std::move(values)) {
  compute_node_gradients();
}

void SdfGrid::compute_node_gradients() {
  const int nx = dims_[0], ny = dims_[1], nz = dims_[2];
  node_grad_.assign(values_.size() * 3, 0.f);
  auto at = [&](int i, int j, int k) { return double(values_[size_t(i) + size_t(nx) * (size_t(j) + size_t(ny) * size_t(k))]); };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int idx[3] = {i, j, k};
        size_t n = size_t(i) + size_t(nx) * (size_t(j) + size_t(ny) * size_t(k));
        for (int a = 0; a < 3; ++a) {
          int lo[3] = {i, j, k}, hi[3] = {i, j, k};
          lo[a] = std::max(0, idx[a] - 1);
          hi[a] = std::min(dims_[size_t(a)] - 1, idx[a] + 1);  // one-sided at the border
          node_grad_[3 * n + size_t(a)] = float((at(hi[0], hi[1], hi[2]) - at(lo[0], lo[1], lo[2])) / (voxel_ * (hi[a] - lo[a])));
        }
      }
}

// Mode 0: value only, 1: exact interpolant gradient, 2: smooth (interpolated node) gradient.
template <int Mode>
double SdfGrid::eval(const Eigen::Vector3d& p, Eigen::Vector3d* grad) const {
  double t[3];
  size_t i0[3];
  Eigen::Vector3d outside = Eigen::Vector3d::Zero();
  bool clamped[3] = {false, false, false};
  for (int a = 0; a < 3; ++a) {
    const int n = dims_[size_t(a)];
    double u = (p[a] - origin_[a]) / voxel_;
    if (u < 0) outside[a] = u * voxel_, u = 0, clamped[a] = true;
    else if (u > n - 1) outside[a] = (u - (n - 1)) * voxel_, u = n - 1, clamped[a] = true;
    size_t c = std::min(size_t(u), size_t(n - 2));
    i0[a] = c;
    t[a] = u - double(c);
  }
  const size_t nx = size_t(dims_[0]), nxy = nx * size_t(dims_[1]);
  const size_t base = i0[0] + nx * i0[1] + nxy * i0[2];
  const size_t off[8] = {0, 1, nx, nx + 1, nxy, nxy + 1, nxy + nx, nxy + nx + 1};
  double c[8];
  for (int q = 0; q < 8; ++q) c[q] = values_[base + off[q]];
  const double tx = t[0], ty = t[1], tz = t[2];
  const double w[8] = {(1 - tx) * (1 - ty) * (1 - tz), tx * (1 - ty) * (1 - tz), (1 - tx) * ty * (1 - tz), tx * ty * (1 - tz),
                       (1 - tx) * (1 - ty) * tz,       tx * (1 - ty) * tz,       (1 - tx) * ty * tz,       tx * ty * tz};
  double v = 0;
  for (int q = 0; q < 8; ++q) v += w[q] * c[q];
  const double out_norm = outside.norm();
  v += out_norm;
  if constexpr (Mode == 1) {
    const double inv = 1.0 / voxel_;
    (*grad)[0] = ((1 - ty) * (1 - tz) * (c[1] - c[0]) + ty * (1 - tz) * (c[3] - c[2]) + (1 - ty) * tz * (c[5] - c[4]) + ty * tz * (c[7] - c[6])) * inv;
    (*grad)[1] = ((1 - tx) * (1 - tz) * (c[2] - c[0]) + tx * (1 - tz) * (c[3] - c[1]) + (1 - tx) * tz * (c[6] - c[4]) + tx * tz * (c[7] - c[5])) * inv;
    (*grad)[2] = ((1 - tx) * (1 - ty) * (c[4] - c[0]) + tx * (1 - ty) * (c[5] - c[1]) + (1 - tx) * ty * (c[6] - c[2]) + tx * ty * (c[7] - c[3])) * inv;
  } else if constexpr (Mode == 2) {
    grad->setZero();
    for (int q = 0; q < 8; ++q) {
      const float* g = &node_grad_[3 * (base + off[q])];
      (*grad)[0] += w[q] * g[0], (*grad)[1] += w[q] * g[1], (*grad)[2] += w[q] * g[2];
    }
  }
  if constexpr (Mode != 0) {
    if (out_norm > 0) {
      for (int a = 0; a < 3; ++a)
        if (clamped[a]) (*grad)[a] = 0;
      *grad += outside / out_norm;
    }
  }
  return v;
}

double SdfGrid::sdf(const Eigen::Vector3d& p) const { return eval<0>(p, nullptr); }
double SdfGrid::sdf_and_grad(const Eigen::Vector3d& p, Eigen::Vector3d& g) const { return eval<1>(p, &g); }
double SdfGrid::sdf_and_smooth_grad(const Eigen::Vector3d& p, Eigen::Vector3d& g) const { return eval<2>(p, &g); }

void SdfGrid::sdf(const double* pts, size_t n, double* vals) const {
  for (size_t i = 0; i < n; ++i) vals[i] = eval<0>(Eigen::Vector3d(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]), nullptr);
}
void SdfGrid::sdf_and_grad(const double* pts, size_t n, double* vals, double* grads) const {
  Eigen::Vector3d g;
  for (size_t i = 0; i < n; ++i) {
    vals[i] = eval<1>(Eigen::Vector3d(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]), &g);
    grads[3 * i] = g[0], grads[3 * i + 1] = g[1], grads[3 * i + 2] = g[2];
  }
}
void SdfGrid::sdf_and_smooth_grad(const double* pts, size_t n, double* vals, double* grads) const {
  Eigen::Vector3d g;
  for (size_t i = 0; i < n; ++i) {
    vals[i] = eval<2>(Eigen::Vector3d(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]), &g);
    grads[3 * i] = g[0], grads[3 * i + 1] = g[1], grads[3 * i + 2] = g[2];
  }
}

void SdfGrid::serialize(BinWriter& w) const {
  w.put(origin_[0]), w.put(origin_[1]), w.put(origin_[2]);
  w.put(voxel_);
  w.put(dims_[0]), w.put(dims_[1]), w.put(dims_[2]);
  w.put_vec(values_);
}

SdfGrid SdfGrid::deserialize(BinReader& r) {
  Eigen::Vector3d o;
  o[0] = r.get<double>(), o[1] = r.get<double>(), o[2] = r.get<double>();
  double voxel = r.get<double>();
  std::array<int, 3> d{r.get<int>(), r.get<int>(), r.get<int>()};
  std::vector<float> v = r.get_vec<float>();
  if (!(voxel > 0) || !o.allFinite() || d[0] < 2 || d[1] < 2 || d[2] < 2 || size_t(d[0]) * size_t(d[1]) * size_t(d[2]) != v.size())
    throw CorruptCache(r.where() + ": inconsistent SDF grid header");
  for (float x : v)
    if (!std::isfinite(x)) throw CorruptCache(r.where() + ": non-finite SDF value");
  return SdfGrid(o, voxel, d, std::move(v));
}

void sdf_grid_layout(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const SdfOptions& opt, Eigen::Vector3d& origin,
                     double& voxel, std::array<int, 3>& dims) {
  const int n = std::max(opt.resolution, 4);
  const Eigen::Vector3d ext = hi - lo;
  const double longest = std::max(ext.maxCoeff(), 1e-9);
  const double pad = opt.padding * longest;
  // n cells along the longest axis cover extent + 2 pad + 2 voxels (a ring of guaranteed-outside nodes).
  voxel = (longest + 2 * pad) / (n - 2);
  for (int a = 0; a < 3; ++a) {
    int cells = std::max(2, int(std::ceil((ext[a] + 2 * pad) / voxel - 1e-9)) + 2);
    dims[size_t(a)] = cells + 1;
    origin[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * cells * voxel;
  }
}

namespace {

struct UnionFind {
  std::vector<uint32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);  // smallest index is the root: node 0 = the box corner
  }
};

}  // namespace

SdfGrid build_sdf(const TriMesh& mesh, const ExactSdf& exact, const SdfOptions& opt, SdfBuildStats* stats) {
  auto t0 = std::chrono::steady_clock::now();
  Eigen::AlignedBox3d box = mesh.bbox();
  Eigen::Vector3d origin;
  double h;
  std::array<int, 3> dims;
  sdf_grid_layout(box.min(), box.max(), opt, origin, h, dims);
  const size_t nx = size_t(dims[0]), ny = size_t(dims[1]), nz = size_t(dims[2]), total = nx * ny * nz;

  std::vector<double> dist(total);
  parallel_for(nz, opt.jobs, [&](size_t k) {
    for (size_t j = 0; j < ny; ++j) {
      const Eigen::Vector3d row = origin + h * Eigen::Vector3d(0.0, double(j), double(k));
      Eigen::Vector3d hint = exact.closest_point(row);
      for (size_t i = 0; i < nx; ++i) dist[i + nx * (j + ny * k)] = exact.distance(row + Eigen::Vector3d(h * double(i), 0, 0), hint);
    }
  });

  // Adjacent nodes a, b (distance h apart) with d(a) + d(b) > h cannot have surface between them.
  // The margin keeps rounding from linking nodes that sit exactly h/2 either side of a face.
  const double link = h * (1 + 1e-6);
  UnionFind uf(total);
  for (size_t k = 0; k < nz; ++k)
    for (size_t j = 0; j < ny; ++j)
      for (size_t i = 0; i < nx; ++i) {
        const size_t n = i + nx * (j + ny * k);
        if (i + 1 < nx && dist[n] + dist[n + 1] > link) uf.unite(uint32_t(n), uint32_t(n + 1));
        if (j + 1 < ny && dist[n] + dist[n + nx] > link) uf.unite(uint32_t(n), uint32_t(n + nx));
        if (k + 1 < nz && dist[n] + dist[n + nx * ny] > link) uf.unite(uint32_t(n), uint32_t(n + nx * ny));
      }
  // One exact inside test per region, at its node farthest from the surface (the most robust query).
  std::vector<uint32_t> root(total);
  std::vector<int> region_of(total, -1);
  std::vector<uint32_t> reps;
  for (size_t n = 0; n < total; ++n) {
    uint32_t r = uf.find(uint32_t(n));
    root[n] = r;
    if (region_of[r] < 0) region_of[r] = int(reps.size()), reps.push_back(uint32_t(n));
    uint32_t& rep = reps[size_t(region_of[r])];
    if (dist[n] > dist[rep]) rep = uint32_t(n);
  }
  std::vector<char> inside(reps.size(), 0);
  const int outside_region = region_of[root[0]];
  parallel_for(reps.size(), opt.jobs, [&](size_t r) {
    if (int(r) == outside_region) return;  // touches the box corner, which the padding keeps outside
    const size_t n = reps[r];
    const size_t i = n % nx, j = (n / nx) % ny, k = n / (nx * ny);
    inside[r] = exact.inside(origin + h * Eigen::Vector3d(double(i), double(j), double(k)));
  });
  std::vector<float> values(total);
  for (size_t n = 0; n < total; ++n) values[n] = float(inside[size_t(region_of[root[n]])] ? -dist[n] : dist[n]);
  if (stats) {
    stats->nodes = total;
    stats->inside_tests = reps.size() - 1;
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return SdfGrid(origin, h, dims, std::move(values));
}

}  // namespace funco::object
