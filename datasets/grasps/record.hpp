#pragma once
// The grasp record every stage exchanges (synthesiser output, filter, evaluation input, generator output),
// and the D(R,O) q-vector convention it converts to and from.
#include <cstdint>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "models/hand/pose.hpp"

namespace funco::grasps {

struct GraspRecord {
  std::string hand, object;                                // hand id (e.g. "allegro"), object id ("contactdb+apple")
  Eigen::Isometry3d T_w = Eigen::Isometry3d::Identity();   // wrist pose in the object frame
  Eigen::VectorXd q;                                       // the hand's D internal joints (no virtual wrist joints)
  std::string method;                                      // optional: producer ("synth", "cmap", "funco", ...)
  std::optional<int64_t> seed;                             // optional: RNG seed that produced it
  std::optional<double> score;                             // optional: producer's score (energy, success, ...)
};

using Vector6d = Eigen::Matrix<double, 6, 1>;

// Euler conversions (intrinsic XYZ, D(R,O)'s virtual joints x→y→z): euler_xyz_to_matrix / matrix_to_euler_xyz in
// models/hand/pose.hpp.
using funco::euler_xyz_to_matrix;
using funco::matrix_to_euler_xyz;

// [tx, ty, tz, roll, pitch, yaw] ↔ pose, T = Trans(t)·Rx·Ry·Rz.
Vector6d pose_to_xyz_euler(const Eigen::Isometry3d& T);
Eigen::Isometry3d xyz_euler_to_pose(const Vector6d& v);

// D(R,O) joint vector: [t(3), euler XYZ(3), joints(D)].
Eigen::VectorXd to_dro_q(const GraspRecord& r);
void set_from_dro_q(GraspRecord& r, const Eigen::Ref<const Eigen::VectorXd>& dro_q);  // needs ≥ 6 values

// Checks a record is usable: names non-empty and free of separators (',', '"', whitespace), all numbers
// finite, rotation orthonormal. InputError prefixed by `where`.
void validate(const GraspRecord& r, const std::string& where);

}  // namespace funco::grasps
