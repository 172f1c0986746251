#pragma once
// Mass properties of a closed, outward-oriented triangle mesh by the divergence theorem (signed tetrahedra
// from the origin): exact for the polyhedron, no sampling. Open or inward meshes give meaningless numbers,
// so callers repair first (see repair.hpp).
#include <Eigen/Core>

#include "models/mesh/mesh.hpp"

namespace funco::object {

inline constexpr double kDefaultDensity = 500.0;  // kg/m^3, the evaluation protocol's density (docs/design.md §9)

struct MassProperties {
  double density = kDefaultDensity;
  double volume = 0;                                        // m^3 (signed: negative when inward-oriented)
  double mass = 0;                                          // kg
  Eigen::Vector3d com = Eigen::Vector3d::Zero();            // centre of mass, object frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();        // about the centre of mass, object axes, kg m^2
};

MassProperties compute_mass_properties(const TriMesh& mesh, double density = kDefaultDensity);

class SdfGrid;
// Mass properties of the solid {sdf < 0} by midpoint integration over sub^3 sub-cells per grid cell:
// for surfaces where the divergence theorem does not apply (overlapping components, open meshes),
// with an error of order surface area x voxel / sub.
MassProperties mass_properties_from_sdf(const SdfGrid& sdf, double density = kDefaultDensity, int sub = 2);

}  // namespace funco::object
