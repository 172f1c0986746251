#pragma once
// Rigid transform as (R, t): lighter than Eigen::Isometry3d in the FK hot loop and explicit about layout.
#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace funco {

struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  static Pose identity() { return {}; }
  static Pose from(const Eigen::Isometry3d& T) { return {T.linear(), T.translation()}; }
  Eigen::Isometry3d iso() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = t;
    return T;
  }
  Pose operator*(const Pose& o) const { return {R * o.R, R * o.t + t}; }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return R * p + t; }
  Pose inverse() const { return {R.transpose(), -(R.transpose() * t)}; }
};

// Rotation from URDF roll-pitch-yaw (fixed-axis XYZ: R = Rz(yaw) Ry(pitch) Rx(roll)).
inline Eigen::Matrix3d rpy_to_matrix(double r, double p, double y) {
  using Eigen::AngleAxisd, Eigen::Vector3d;
  return (AngleAxisd(y, Vector3d::UnitZ()) * AngleAxisd(p, Vector3d::UnitY()) * AngleAxisd(r, Vector3d::UnitX()))
      .toRotationMatrix();
}

}  // namespace funco

namespace funco {

// Intrinsic XYZ Euler angles, R = Rx(roll) Ry(pitch) Rz(yaw): the rotation D(R,O)'s chain of virtual
// revolute joints (x, then y, then z) produces.
inline Eigen::Matrix3d euler_xyz_to_matrix(double roll, double pitch, double yaw) {
  using Eigen::AngleAxisd, Eigen::Vector3d;
  return (AngleAxisd(roll, Vector3d::UnitX()) * AngleAxisd(pitch, Vector3d::UnitY()) * AngleAxisd(yaw, Vector3d::UnitZ()))
      .toRotationMatrix();
}
inline Eigen::Matrix3d euler_xyz_to_matrix(const Eigen::Vector3d& e) { return euler_xyz_to_matrix(e.x(), e.y(), e.z()); }

// Inverse of euler_xyz_to_matrix. Yaw is solved from the rotation that remains after roll and pitch, so the
// angles reproduce R to rounding even next to gimbal lock; at the lock itself only roll ± yaw is defined and
// yaw is 0.
inline Eigen::Vector3d matrix_to_euler_xyz(const Eigen::Matrix3d& R) {
  using Eigen::AngleAxisd, Eigen::Vector3d;
  double cb = std::hypot(R(0, 0), R(0, 1));
  double b = std::atan2(R(0, 2), cb);
  double a;
  if (cb > 1e-12) {
    a = std::atan2(-R(1, 2), R(2, 2));
  } else {  // Q = R Ry(b)^T = Rx(a)
    Eigen::Matrix3d Q = R * AngleAxisd(b, Vector3d::UnitY()).toRotationMatrix().transpose();
    a = std::atan2(Q(2, 1), Q(1, 1));
  }
  Eigen::Matrix3d M = (AngleAxisd(a, Vector3d::UnitX()) * AngleAxisd(b, Vector3d::UnitY())).toRotationMatrix().transpose() * R;
  return {a, b, std::atan2(M(1, 0), M(0, 0))};
}

}  // namespace funco
