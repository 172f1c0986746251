#pragma once
// The rigid bodies a grasp simulator makes of a hand, shared by the Simbody and the MuJoCo engines so both see
// the same multibody: one body per moving link plus the root, fixed links merged into their parent body, and the
// protocol's link masses (docs/simulation.md, "Hand bodies"): a solid box over the body's geometry bounds (collision
// mesh, visual if none) at link_density, half filled, at least min_link_mass.
#include <vector>

#include <Eigen/Core>

#include "models/hand/hand_model.hpp"
#include "models/geometry/pose.hpp"

namespace funco::eval {

struct HandBody {
  int link = 0;                     // the link whose frame is the body frame (root or a movable link)
  int parent_body = -1;             // -1 for the root
  Pose X_parent_joint;              // parent body frame -> joint frame at zero joint value
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // joint axis in the joint (= body) frame, unit
  JointType type = JointType::Fixed;
  int dof = -1;
  double mult = 1, offset = 0;      // joint value = mult * q[dof] + offset
  double lo = 0, hi = 0;            // joint value limits (mult applied, ordered)
  double mass = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();      // body frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the COM, body axes
};

struct HandBodies {
  std::vector<HandBody> bodies;     // parents before children; bodies[0] is the root
  std::vector<int> body_of_link;    // per link
  std::vector<Pose> link_in_body;   // per link: link frame in its body's frame (identity for body links)
};

// Links are in topological order (HandModel), so parents come first. InputError for a model without links.
HandBodies hand_bodies(const HandModel& model, double link_density, double min_link_mass);

}  // namespace funco::eval
