#pragma once
// Dense, bounded surface sampling and convex hulls: what measuring a penetration on the real surfaces needs
// (models/hand/surface_depth.hpp). A signed distance is 1-Lipschitz, so the deepest point of a surface inside
// a solid is at most `radius` deeper than the deepest of points that cover the surface within `radius`.
#include <vector>

#include <Eigen/Core>

#include "models/mesh/mesh.hpp"

namespace funco {

// Points such that every point of every triangle of `mesh` lies within `radius` of one of them: each triangle is
// split into n^2 triangles similar to it, n = ceil(longest edge / (sqrt(3) radius)); every point of a triangle with
// longest edge l lies within l / sqrt(3) of one of its corners. Shared corners and edges are emitted once.
// triangle (optional): for each point, a triangle it lies on. InputError for radius <= 0 or non-finite.
std::vector<Eigen::Vector3d> covering_points(const TriMesh& mesh, double radius, std::vector<int>* triangle = nullptr);

// A convex polytope as planes n . x = d (n outward, unit). For a point inside, signed_distance is exact (minus the
// distance to the boundary); outside it is a lower bound of the distance, still > 0.
struct ConvexHull {
  std::vector<Eigen::Vector3d> normals;
  std::vector<double> offsets;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // of the bounding ball of the hull's vertices
  double radius = 0;
  double volume = 0;
  bool solid() const { return !normals.empty(); }  // false for fewer than 4 non-coplanar points
  double signed_distance(const Eigen::Vector3d& p) const;
  // Whether p is more than `floor` inside (then depth = −signed_distance(p)); stops at the first facet that says
  // no, which is most of them for the points a broad phase lets through.
  bool deeper_than(const Eigen::Vector3d& p, double floor, double& depth) const;
};

// The convex hull of the points (CGAL's convex_hull_3). A flat or degenerate set (volume below 1e-12 m^3) gives
// a hull that is not solid(), since nothing can be inside it.
ConvexHull convex_hull(const std::vector<Eigen::Vector3d>& points);

}  // namespace funco
