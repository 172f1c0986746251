#include "models/mesh/covering.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/convex_hull_3.h>

#include "pipeline/core/error.hpp"

namespace funco {

std::vector<Eigen::Vector3d> covering_points(const TriMesh& mesh, double radius, std::vector<int>* triangle) {
  if (!(radius > 0) || !std::isfinite(radius)) throw InputError("covering_points: radius must be a finite value > 0");
  std::vector<Eigen::Vector3d> out(mesh.vertices.begin(), mesh.vertices.end());
  std::vector<int> tri(out.size(), -1);
  for (size_t t = mesh.triangles.size(); t-- > 0;)
    for (int v : mesh.triangles[t]) tri[size_t(v)] = int(t);
  auto emit = [&](const Eigen::Vector3d& p, size_t t) { out.push_back(p), tri.push_back(int(t)); };
  const double step = std::sqrt(3.0) * radius;  // longest edge of a sub-triangle
  // Each triangle's grid, with the points on an edge computed from its lower vertex index so that two triangles
  // split alike emit them once (a neighbour split differently adds its own).
  std::set<std::tuple<int, int, int>> edges_done;  // (lower vertex, upper vertex, split)
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    double l = 0;
    for (int k = 0; k < 3; ++k) l = std::max(l, (mesh.corner(t, (k + 1) % 3) - mesh.corner(t, k)).norm());
    const int n = std::max(1, int(std::ceil(l / step)));
    for (int k = 0; k < 3; ++k) {
      auto [lo, hi] = std::minmax(f[k], f[(k + 1) % 3]);
      if (!edges_done.insert({lo, hi, n}).second) continue;
      const Eigen::Vector3d a = mesh.vertices[size_t(lo)], b = mesh.vertices[size_t(hi)];
      for (int i = 1; i < n; ++i) emit(a + (b - a) * (double(i) / n), t);
    }
    const Eigen::Vector3d a = mesh.corner(t, 0), b = mesh.corner(t, 1), c = mesh.corner(t, 2);
    for (int i = 1; i < n; ++i)
      for (int j = 1; i + j < n; ++j) emit(a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n), t);
  }
  if (triangle) *triangle = std::move(tri);
  return out;
}

double ConvexHull::signed_distance(const Eigen::Vector3d& p) const {
  double s = -INFINITY;
  for (size_t f = 0; f < normals.size(); ++f) s = std::max(s, normals[f].dot(p) - offsets[f]);
  return s;
}

bool ConvexHull::deeper_than(const Eigen::Vector3d& p, double floor, double& depth) const {
  double s = -INFINITY;
  for (size_t f = 0; f < normals.size(); ++f) {
    s = std::max(s, normals[f].dot(p) - offsets[f]);
    if (-s <= floor) return false;
  }
  depth = -s;
  return solid();
}

ConvexHull convex_hull(const std::vector<Eigen::Vector3d>& points) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Mesh = CGAL::Surface_mesh<K::Point_3>;
  ConvexHull h;
  if (points.size() < 4) return h;
  std::vector<K::Point_3> pts;
  pts.reserve(points.size());
  for (auto& p : points) pts.emplace_back(p.x(), p.y(), p.z());
  Mesh sm;
  CGAL::convex_hull_3(pts.begin(), pts.end(), sm);
  std::vector<Eigen::Vector3d> v;
  for (auto vi : sm.vertices()) {
    const auto& p = sm.point(vi);
    v.emplace_back(p.x(), p.y(), p.z());
  }
  Eigen::Vector3d lo = v[0], hi = v[0];
  for (auto& x : v) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  h.centre = 0.5 * (lo + hi);
  for (auto& x : v) h.radius = std::max(h.radius, (x - h.centre).norm());
  double vol = 0;
  for (auto f : sm.faces()) {
    std::vector<Eigen::Vector3d> c;
    for (auto vi : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
      const auto& p = sm.point(vi);
      c.emplace_back(p.x(), p.y(), p.z());
    }
    if (c.size() != 3) return ConvexHull{};  // a flat set comes back as one polygon
    Eigen::Vector3d n = (c[1] - c[0]).cross(c[2] - c[0]);
    vol += (c[0] - h.centre).dot(n) / 6;
    if (n.norm() < 1e-18) continue;  // a sliver: its neighbours carry the plane
    n.normalize();
    h.normals.push_back(n);
    h.offsets.push_back(n.dot(c[0]));
  }
  h.volume = vol;
  if (!(vol > 1e-12)) return ConvexHull{};
  return h;
}

}  // namespace funco
