#pragma once
// Self-collision of a hand by FCL between link collision meshes (visual where a link has none). Only links on
// different branches of the kinematic tree are tested (finger vs finger: along one chain meshes meet at every
// joint), and never pairs that already overlap at the reference configurations given at construction. Thread-safe: geometry is shared read-only.
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "models/hand/hand_model.hpp"

namespace funco::synth {

class SelfCollision {
 public:
  SelfCollision(const HandModel& m, const std::vector<Eigen::VectorXd>& reference_configs);
  ~SelfCollision();
  // True when two tested links' meshes intersect for these link poses (FkWorkspace::link).
  bool collides(const std::vector<Pose>& link_poses) const;
  // The colliding tested pairs (link indices), for diagnostics.
  std::vector<std::pair<int, int>> colliding(const std::vector<Pose>& link_poses) const;
  int pairs() const { return int(pairs_.size()); }

 private:
  struct Geom;
  bool pair_collides(int a, int b, const std::vector<Pose>& poses) const;
  std::vector<std::unique_ptr<Geom>> geom_;  // per link, null without a mesh
  std::vector<std::pair<int, int>> pairs_;
};

}  // namespace funco::synth
