#include "models/object/sampling.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "pipeline/core/error.hpp"

namespace funco::object {

SurfaceSamples sample_surface(const TriMesh& mesh, size_t n, uint64_t seed) {
  std::vector<double> cdf(mesh.num_triangles());
  double total = 0;
  for (size_t t = 0; t < mesh.num_triangles(); ++t) {
    total += mesh.triangle_area(t);
    cdf[t] = total;
  }
  if (!(total > 0)) throw InputError("sample_surface: mesh has zero surface area");
  std::mt19937_64 rng(seed);
  // Own uniform mapping: std::uniform_real_distribution is implementation-defined.
  auto uniform = [&rng] { return double(rng() >> 11) * 0x1.0p-53; };
  SurfaceSamples s;
  s.points.resize(3 * n);
  s.normals.resize(3 * n);
  for (size_t i = 0; i < n; ++i) {
    const double r = uniform() * total;
    size_t t = size_t(std::upper_bound(cdf.begin(), cdf.end(), r) - cdf.begin());
    t = std::min(t, cdf.size() - 1);
    while (t > 0 && cdf[t] == cdf[t - 1]) --t;  // never land on a zero-area triangle
    const double su = std::sqrt(uniform()), v = uniform();
    const Eigen::Vector3d a = mesh.corner(t, 0), b = mesh.corner(t, 1), c = mesh.corner(t, 2);
    const Eigen::Vector3d p = (1 - su) * a + su * (1 - v) * b + su * v * c;
    const Eigen::Vector3d nrm = (b - a).cross(c - a).normalized();
    for (int k = 0; k < 3; ++k) {
      s.points[3 * i + size_t(k)] = float(p[k]);
      s.normals[3 * i + size_t(k)] = float(nrm[k]);
    }
  }
  return s;
}

double object_scale(const SurfaceSamples& s) {
  double r2 = 0;
  for (size_t i = 0; i < s.size(); ++i)
    r2 = std::max(r2, double(s.points[3 * i]) * s.points[3 * i] + double(s.points[3 * i + 1]) * s.points[3 * i + 1] +
                          double(s.points[3 * i + 2]) * s.points[3 * i + 2]);
  return std::sqrt(r2);
}

}  // namespace funco::object
