#pragma once
// The URDF's own link frames in a pose, for writing an annotation (docs/annotation.md, step 2): where each link
// sits, which way its axes point in the root (wrist) frame, the joint it turns about, which way it extends (its
// geometry's box and the offset to its child) and whether the pose had to clamp its joint into the limits.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "models/hand/hand_model.hpp"

namespace funco {

struct LinkFrame {
  int index = 0;
  std::string link, joint, parent;  // parent: the parent link's name ("" for the root)
  std::string joint_type;           // "fixed", "revolute", "prismatic", ... ("" for the root)
  Pose pose;                        // the link frame in the root frame
  Eigen::Vector3d joint_axis = Eigen::Vector3d::Zero();  // in the link frame; zero when fixed
  int dof = -1;                     // q index of the joint (its leader for a mimic joint)
  bool mimic = false;
  double q = 0, lower = 0, upper = 0;  // the joint's value in this pose and its limits (dof >= 0)
  bool clamped = false;                // the open pose moved q = 0 into the limits
  bool has_geometry = false;
  Eigen::Vector3d extent_lo = Eigen::Vector3d::Zero(), extent_hi = Eigen::Vector3d::Zero();  // geometry box, link frame
  bool has_child = false;
  Eigen::Vector3d child_offset = Eigen::Vector3d::Zero();  // origin of the first child link, in this link's frame
};

// The open pose of the annotation docs: every joint at 0, clamped into its limits.
Eigen::VectorXd open_pose(const HandModel& m);
// Every link's frame at q (root frame = the root link's); `clamped` is set for joints where q differs from 0.
std::vector<LinkFrame> link_frames(const HandModel& m, const Eigen::VectorXd& q);
// The axis (+x, -y, ...) of the link frame closest to `v`, and the cosine between them; "" for a zero vector.
std::string nearest_axis(const Eigen::Vector3d& v, double* cosine = nullptr);

}  // namespace funco
