#include "models/object/mass.hpp"

#include <Eigen/Dense>

#include "models/object/sdf.hpp"

namespace funco::object {

MassProperties compute_mass_properties(const TriMesh& mesh, double density) {
  // Accumulate volume, first moment and the second-moment (covariance) matrix of the solid.
  // Tetrahedron (0, a, b, c): C = det/120 * (a a' + b b' + c c' + s s'), s = a + b + c.
  double vol6 = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3d a = mesh.corner(t, 0), b = mesh.corner(t, 1), c = mesh.corner(t, 2);
    const double det = a.dot(b.cross(c));
    const Eigen::Vector3d s = a + b + c;
    vol6 += det;
    first += det * s;
    cov += det * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  MassProperties mp;
  mp.density = density;
  mp.volume = vol6 / 6.0;
  mp.mass = density * mp.volume;
  if (vol6 == 0) return mp;
  mp.com = first / (4.0 * vol6);              // (det/6 * s/4) summed over volume
  Eigen::Matrix3d C = density * cov / 120.0;  // about the origin
  C -= mp.mass * mp.com * mp.com.transpose();  // parallel-axis shift to the centre of mass
  mp.inertia = C.trace() * Eigen::Matrix3d::Identity() - C;
  return mp;
}

MassProperties mass_properties_from_sdf(const SdfGrid& sdf, double density, int sub) {
  const auto& d = sdf.dims();
  const double a = sdf.voxel() / sub, cell_vol = a * a * a;
  double count = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (int k = 0; k < (d[2] - 1) * sub; ++k)
    for (int j = 0; j < (d[1] - 1) * sub; ++j)
      for (int i = 0; i < (d[0] - 1) * sub; ++i) {
        const Eigen::Vector3d p = sdf.origin() + a * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
        if (sdf.sdf(p) >= 0) continue;
        count += 1;
        first += p;
        second += p * p.transpose();
      }
  MassProperties mp;
  mp.density = density;
  mp.volume = count * cell_vol;
  mp.mass = density * mp.volume;
  if (count == 0) return mp;
  mp.com = first / count;
  const double m_cell = density * cell_vol;
  // Each sub-cube also carries its own second moment a^2/12 per axis.
  Eigen::Matrix3d C = m_cell * second + mp.mass * (a * a / 12.0) * Eigen::Matrix3d::Identity();
  C -= mp.mass * mp.com * mp.com.transpose();
  mp.inertia = C.trace() * Eigen::Matrix3d::Identity() - C;
  return mp;
}

}  // namespace funco::object
