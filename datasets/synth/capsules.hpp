#pragma once
// Capsule proxies of hand links for the energy's link-vs-link self-penetration term: a segment along the
// principal axis of the link's collision mesh (visual where none) and a radius. Capsule distance is the
// segment distance minus both radii; its gradient is the closest-point direction (Danskin), so the term is
// differentiable wherever the closest points are unique.
#include <vector>

#include <Eigen/Core>

#include "models/hand/hand_model.hpp"

namespace funco::synth {

struct Capsule {
  int link = -1;
  Eigen::Vector3d a, b;  // segment end points, link frame
  double radius = 0;
};

// One capsule per link with a mesh: axis = largest principal direction of the mesh vertices, radius = mean
// vertex distance from that axis (between the inscribed and circumscribed radii of a box-like link), the
// segment spans the vertex extent along the axis shortened by the radius at each end.
std::vector<Capsule> fit_capsules(const HandModel& m);

// Capsule index pairs on different branches of the kinematic tree whose capsules are apart at every
// reference configuration (pairs overlapping there are intrinsic to the coarse proxies, not collisions).
std::vector<std::pair<int, int>> capsule_pairs(const HandModel& m, const std::vector<Capsule>& caps,
                                               const std::vector<Eigen::VectorXd>& reference_configs);

// Closest points of segments [p0, p1] and [q0, q1]: parameters s, t in [0, 1]; returns the distance.
double segment_closest(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                       const Eigen::Vector3d& q1, double& s, double& t);

}  // namespace funco::synth
