#include "datasets/grasps/record.hpp"

#include <cctype>
#include <cmath>

#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"

namespace funco::grasps {

Vector6d pose_to_xyz_euler(const Eigen::Isometry3d& T) {
  Vector6d v;
  v.head<3>() = T.translation();
  v.tail<3>() = matrix_to_euler_xyz(T.linear());
  return v;
}

Eigen::Isometry3d xyz_euler_to_pose(const Vector6d& v) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = v.head<3>();
  T.linear() = euler_xyz_to_matrix(v(3), v(4), v(5));
  return T;
}

Eigen::VectorXd to_dro_q(const GraspRecord& r) {
  Eigen::VectorXd out(6 + r.q.size());
  out.head<6>() = pose_to_xyz_euler(r.T_w);
  out.tail(r.q.size()) = r.q;
  return out;
}

void set_from_dro_q(GraspRecord& r, const Eigen::Ref<const Eigen::VectorXd>& dro_q) {
  if (dro_q.size() < 6) throw InputError("D(R,O) q needs at least 6 values (t, euler), got " + std::to_string(dro_q.size()));
  r.T_w = xyz_euler_to_pose(dro_q.head<6>());
  r.q = dro_q.tail(dro_q.size() - 6);
  r.dro_layout = true;
}

void require_hand_layout(const std::vector<GraspRecord>& records, const std::string& where) {
  for (size_t i = 0; i < records.size(); ++i)
    if (records[i].dro_layout)
      fail_input(where, "record " + std::to_string(i) + " (" + records[i].hand + ") is in D(R,O)'s layout; read the file with "
                        "read_hand_grasps (the funco commands do) to convert it with the hand's URDF");
}

static void check_name(const std::string& s, const char* what, const std::string& where) {
  if (s.empty()) fail_input(where, std::string(what) + " name is empty");
  for (char c : s)
    if (c == ',' || c == '"' || std::isspace(static_cast<unsigned char>(c)) || static_cast<unsigned char>(c) < 0x20)
      fail_input(where, std::string(what) + " name '" + s + "' contains a separator (comma, quote or whitespace)");
}

void validate(const GraspRecord& r, const std::string& where) {
  check_name(r.hand, "hand", where);
  check_name(r.object, "object", where);
  if (!r.method.empty()) check_name(r.method, "method", where);
  if (!r.T_w.matrix().allFinite()) fail_input(where, "wrist pose has NaN/Inf");
  if (!r.q.allFinite()) fail_input(where, "joint vector has NaN/Inf");
  if (r.score && !std::isfinite(*r.score)) fail_input(where, "score is NaN/Inf");
  if (r.T_w.translation().norm() > kMaxWristDistance)
    fail_input(where, "wrist " + std::to_string(r.T_w.translation().norm()) + " m from the object's origin (more than " +
                          std::to_string(int(kMaxWristDistance)) + " m: not a grasp)");
  for (Eigen::Index d = 0; d < r.q.size(); ++d)
    if (std::fabs(r.q(d)) > kMaxJointValue)
      fail_input(where, strprintf("joint %ld = %g (beyond +-%g: not a joint value)", long(d), r.q(d), kMaxJointValue));
  const Eigen::Matrix3d R = r.T_w.linear();
  double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (err > 1e-6 || R.determinant() < 0) fail_input(where, "wrist rotation is not a proper rotation (orthonormality error " + std::to_string(err) + ")");
}

}  // namespace funco::grasps
