#pragma once
// The grasp record every stage exchanges (synthesiser output, filter, evaluation input, generator output),
// and the D(R,O) q-vector convention it converts to and from.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "models/geometry/pose.hpp"

namespace funco::grasps {

struct GraspRecord {
  std::string hand, object;                                // hand id (e.g. "allegro"), object id ("contactdb+apple")
  Eigen::Isometry3d T_w = Eigen::Isometry3d::Identity();   // wrist pose in the object frame
  Eigen::VectorXd q;                                       // the hand's D internal joints (no virtual wrist joints)
  std::string method;                                      // optional: producer ("synth", "cmap", "funco", ...)
  std::optional<int64_t> seed;                             // optional: RNG seed that produced it
  std::optional<double> score;                             // optional: producer's score (energy, success, ...)
  // Set by readers of D(R,O)'s layout (`dro_q`, .pt): T_w is then the pose of D(R,O)'s last virtual link and q its
  // joint vector after the six virtual joints (mimic joints included), which differ from the hand's root pose and
  // internal joints when its URDF mounts the root with an offset (ShadowHand: 90° about z) or has mimic joints.
  // `read_hand_grasps` (stages/grasp_files.hpp) converts such records with the hand's model.
  bool dro_layout = false;
};

using Vector6d = Eigen::Matrix<double, 6, 1>;

// Euler conversions (intrinsic XYZ, D(R,O)'s virtual joints x→y→z): euler_xyz_to_matrix / matrix_to_euler_xyz in
// models/geometry/pose.hpp.
using funco::euler_xyz_to_matrix;
using funco::matrix_to_euler_xyz;

// [tx, ty, tz, roll, pitch, yaw] ↔ pose, T = Trans(t)·Rx·Ry·Rz.
Vector6d pose_to_xyz_euler(const Eigen::Isometry3d& T);
Eigen::Isometry3d xyz_euler_to_pose(const Vector6d& v);

// D(R,O) joint vector: [t(3), euler XYZ(3), joints(D)] from T_w and q as they are (no hand model involved).
Eigen::VectorXd to_dro_q(const GraspRecord& r);
// The inverse; marks the record `dro_layout`. Needs ≥ 6 values.
void set_from_dro_q(GraspRecord& r, const Eigen::Ref<const Eigen::VectorXd>& dro_q);
// InputError naming `where` when a record is still in D(R,O)'s layout: the pose layout and .fgs files hold the
// hand's root pose and internal joints only.
void require_hand_layout(const std::vector<GraspRecord>& records, const std::string& where);

// Checks a record is usable: names non-empty and free of separators (',', '"', whitespace), all numbers
// finite, rotation orthonormal. InputError prefixed by `where`.
void validate(const GraspRecord& r, const std::string& where);
// Farther than this from the object's origin a wrist pose is not a grasp (object frames are centred on the object).
constexpr double kMaxWristDistance = 10.0;  // m
// No joint of a hand turns or slides this far (rad or m): a larger value is damage, refused by every reader. Joints
// far outside their own limits are refused where the hand is known (simulate_records).
constexpr double kMaxJointValue = 100.0;

}  // namespace funco::grasps
