#include "models/hand/targets.hpp"

#include <cmath>
#include <limits>

namespace funco {

Eigen::Matrix3d axis_angle_to_rotation(const Eigen::Vector3d& v) {
  double a = v.norm();
  return a > 0 ? Eigen::AngleAxisd(a, v / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

static void put_pose(float* dst, const Pose& p) {
  Eigen::Vector3d aa = rotation_to_axis_angle(p.R);
  for (int c = 0; c < 3; ++c) dst[c] = float(p.t[c]), dst[3 + c] = float(aa[c]);
}

static Pose get_pose(const float* src) {
  return {axis_angle_to_rotation(Eigen::Vector3d(src[3], src[4], src[5])), Eigen::Vector3d(src[0], src[1], src[2])};
}

GraspTarget grasp_target(const HandModel& m, const FunctionalHand& fh, const Pose& T_w, const Eigen::VectorXd& q,
                         FkWorkspace& ws) {
  GraspTarget g;
  forward_kinematics(m, T_w, q, ws);
  std::vector<Pose> world, rel;
  part_poses(fh, ws, world);
  wrist_relative(fh, world, rel);
  for (int s = 0; s < kSlots; ++s) {
    int pi = fh.slot_part[s];
    if (pi < 0) continue;
    g.valid[s] = 1;
    put_pose(&g.pose[s * kStateDim], pi == 0 ? world[0] : rel[pi]);
  }
  return g;
}

void target_to_x0(const GraspTarget& g, const HandTensors& ref, int k, double scale, float* x0) {
  std::fill(x0, x0 + kSlots * kStateDim, 0.f);
  for (int s = 0; s < kSlots; ++s) {
    if (!g.valid[s]) continue;
    Pose p = get_pose(&g.pose[s * kStateDim]);
    float* out = x0 + s * kStateDim;
    if (s == 0) {
      p.t /= scale;
      put_pose(out, p);
      continue;
    }
    Pose r = get_pose(&ref.ref_poses[(size_t(k) * kSlots + s) * kStateDim]);
    Eigen::Vector3d dt = (p.t - r.t) / scale, dw = rotation_to_axis_angle(r.R.transpose() * p.R);
    for (int c = 0; c < 3; ++c) out[c] = float(dt[c]), out[3 + c] = float(dw[c]);
  }
}

Pose x_to_wrist_pose(const float* x, double scale) {
  Pose w = get_pose(x);
  w.t *= scale;
  return w;
}

std::vector<Eigen::Vector3d> x_to_part_positions(const float* x, const HandTensors& ref, int k, double scale,
                                                 bool right_handed) {
  std::vector<Eigen::Vector3d> out(kSlots, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  Pose wrist = x_to_wrist_pose(x, scale);
  for (int s = 0; s < kSlots; ++s) {
    if (!ref.valid[s]) continue;
    if (s == 0) {
      out[s] = wrist.t;
      continue;
    }
    Pose r = get_pose(&ref.ref_poses[(size_t(k) * kSlots + s) * kStateDim]);
    Eigen::Vector3d t = r.t + scale * Eigen::Vector3d(x[s * kStateDim], x[s * kStateDim + 1], x[s * kStateDim + 2]);
    Pose rel{r.R * axis_angle_to_rotation(Eigen::Vector3d(x[s * kStateDim + 3], x[s * kStateDim + 4], x[s * kStateDim + 5])), t};
    if (right_handed) rel = mirror_lateral(rel);  // back from the left-hand convention
    out[s] = (wrist * rel).t;
  }
  return out;
}

}  // namespace funco
