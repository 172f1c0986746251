#pragma once
// Exact signed distance to a triangle mesh (CGAL AABB tree): the reference the SDF grid is built from and
// checked against. Inside test by ray parity (CGAL Side_of_triangle_mesh) for closed meshes that bound a
// volume, otherwise by the generalised winding number (robust to holes). Negative inside.
// Queries are const and thread-safe after construction.
#include <memory>

#include <Eigen/Core>

#include "models/mesh/mesh.hpp"
#include "models/object/repair.hpp"

namespace funco::object {

class ExactSdf {
 public:
  ExactSdf(const TriMesh& mesh, InsideMethod inside);
  ~ExactSdf();
  ExactSdf(const ExactSdf&) = delete;
  ExactSdf& operator=(const ExactSdf&) = delete;

  double distance(const Eigen::Vector3d& p) const;  // unsigned, to the closest surface point
  // Same, seeded with a surface point near the answer (in: hint, out: the closest point); faster for
  // sweeps over neighbouring queries such as grid rows.
  double distance(const Eigen::Vector3d& p, Eigen::Vector3d& hint) const;
  Eigen::Vector3d closest_point(const Eigen::Vector3d& p) const;
  bool inside(const Eigen::Vector3d& p) const;
  double signed_distance(const Eigen::Vector3d& p) const { return inside(p) ? -distance(p) : distance(p); }
  InsideMethod inside_method() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Generalised winding number of a triangle surface at p (Jacobson et al. 2013: sum of signed solid
// angles / 4 pi, van Oosterom–Strackee formula): ~1 inside a closed outward surface, ~0 outside,
// degrades gracefully across holes. O(triangles) per query; exact, no acceleration.
double winding_number(const TriMesh& mesh, const Eigen::Vector3d& p);

}  // namespace funco::object
