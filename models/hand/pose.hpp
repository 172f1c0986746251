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
inline Eigen::Matrix3d euler_xyz_to_matrix(const Eigen::Vector3d& e) {
  using Eigen::AngleAxisd, Eigen::Vector3d;
  return (AngleAxisd(e.x(), Vector3d::UnitX()) * AngleAxisd(e.y(), Vector3d::UnitY()) *
          AngleAxisd(e.z(), Vector3d::UnitZ()))
      .toRotationMatrix();
}

inline Eigen::Vector3d matrix_to_euler_xyz(const Eigen::Matrix3d& R) {
  double s = std::clamp(R(0, 2), -1.0, 1.0);
  double pitch = std::asin(s);
  if (std::abs(s) > 1 - 1e-12)  // gimbal lock: only roll ± yaw is defined; put it all in roll
    return {std::atan2(R(2, 1), R(1, 1)), pitch, 0.0};
  return {std::atan2(-R(1, 2), R(2, 2)), pitch, std::atan2(-R(0, 1), R(0, 0))};
}

}  // namespace funco
