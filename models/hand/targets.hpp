#pragma once
// Grasp state of docs/design.md §6: x ∈ R^{25×6} (translation + axis-angle per slot).
//   wrist slot: the wrist part's pose in the object frame, translation divided by the object scale;
//   other slots: residual from the reference pose R_k (translation / scale, log(R_ref^T R)), both in the
//   wrist-relative left-hand convention.
// GraspTarget keeps the scale-free absolute poses (what the `targets` stage caches); x0 is formed against any
// of the hand's sampled reference configurations at training time.
#include <array>
#include <vector>

#include "models/hand/functional.hpp"
#include "models/hand/hand_tensors.hpp"

namespace funco {

constexpr int kStateDim = 6;

struct GraspTarget {
  std::array<float, kSlots * kStateDim> pose{};  // wrist: object frame; others: wrist-relative (mirrored), metres
  std::array<uint8_t, kSlots> valid{};
};

GraspTarget grasp_target(const HandModel& m, const FunctionalHand& fh, const Pose& T_w, const Eigen::VectorXd& q,
                         FkWorkspace& ws);

// x0 (25×6, row-major) for reference configuration k of the hand tensors; invalid slots are zero.
void target_to_x0(const GraspTarget& g, const HandTensors& ref, int k, double object_scale, float* x0);

// Inverse for generation: world (object-frame) positions of every part's frame origin from x (25×6) and the
// reference k; invalid slots get NaN.
std::vector<Eigen::Vector3d> x_to_part_positions(const float* x, const HandTensors& ref, int k, double object_scale,
                                                 bool right_handed);
// The wrist part pose encoded in x.
Pose x_to_wrist_pose(const float* x, double object_scale);

Eigen::Matrix3d axis_angle_to_rotation(const Eigen::Vector3d& v);

}  // namespace funco
