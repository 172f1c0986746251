#pragma once
// Realisation of a grasp state (docs/design.md §11): x (25×6) against reference configuration k → part positions →
// IK from the wrist pose it encodes and q_ref[k] → a grasp record (wrist pose + joint angles). Shared by the
// generator and by `funco targets --realise`, which round-trips training grasps through x0 and IK to measure
// how much of a hand's data the state + IK can represent. The IK solver and its targets are sized once per
// hand; realise() still allocates the part positions it decodes and the record it returns.
#include <vector>

#include "datasets/grasps/record.hpp"
#include "models/hand/hand_tensors.hpp"
#include "models/hand/ik.hpp"

namespace funco {

class PartRealiser {
 public:
  // Everything must outlive the realiser; `tensors` are the hand's HandTensors (same functional options as fh).
  PartRealiser(const HandModel& hand, const FunctionalHand& fh, const HandTensors& tensors, IkOptions opt = {});

  // `rms` (optional): the IK's RMS distance to the part positions (m). The record's method is "funco".
  grasps::GraspRecord realise(const float* x, int reference, double object_scale, double* rms = nullptr);

 private:
  const HandModel& m_;
  const FunctionalHand& fh_;
  const HandTensors& t_;
  IkSolver ik_;
  std::vector<Pose> wrist_at_ref_;  // wrist part pose relative to the root at each reference configuration
  std::vector<int> part_slot_;
  std::vector<Eigen::Vector3d> targets_;
  std::vector<double> weights_;
  Eigen::VectorXd q0_;
};

// Mean and maximum of realised grasps' IK RMS values (0 for none), as the generate and targets reports give them.
struct IkFitSummary {
  double mean = 0, max = 0;
};
IkFitSummary summarise_ik_fit(const std::vector<double>& rms);

}  // namespace funco
