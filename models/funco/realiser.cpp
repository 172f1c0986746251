#include "models/funco/realiser.hpp"

#include <algorithm>
#include <stdexcept>

#include "models/hand/targets.hpp"

namespace funco {

PartRealiser::PartRealiser(const HandModel& hand, const FunctionalHand& fh, const HandTensors& tensors, IkOptions opt)
    : m_(hand), fh_(fh), t_(tensors), ik_(hand, fh, opt), targets_(fh.parts.size()), weights_(fh.parts.size(), 1.0),
      q0_(hand.dof()) {
  if (tensors.dof != hand.dof() || tensors.valid_count() != fh.valid_parts())
    throw std::invalid_argument("PartRealiser: hand tensors of '" + tensors.hand + "' do not match the hand model");
  FkWorkspace ws(hand);
  std::vector<Pose> world;
  for (int k = 0; k < tensors.references; ++k) {
    Eigen::VectorXd q(hand.dof());
    for (int d = 0; d < hand.dof(); ++d) q[d] = tensors.q_ref[size_t(k * hand.dof() + d)];
    forward_kinematics(hand, Pose::identity(), q, ws);
    part_poses(fh, ws, world);
    wrist_at_ref_.push_back(world[0]);
  }
  part_slot_.assign(fh.parts.size(), -1);
  for (int s = 0; s < kSlots; ++s)
    if (fh.slot_part[size_t(s)] >= 0) part_slot_[size_t(fh.slot_part[size_t(s)])] = s;
}

grasps::GraspRecord PartRealiser::realise(const float* x, int k, double scale, double* rms) {
  if (k < 0 || k >= t_.references) throw std::invalid_argument("PartRealiser: reference index out of range");
  std::vector<Eigen::Vector3d> pos = x_to_part_positions(x, t_, k, scale, t_.right_handed);
  for (size_t p = 0; p < fh_.parts.size(); ++p) targets_[p] = pos[size_t(part_slot_[p])];
  Pose root0 = x_to_wrist_pose(x, scale) * wrist_at_ref_[size_t(k)].inverse();  // puts the wrist part there at q_ref
  for (int d = 0; d < m_.dof(); ++d) q0_[d] = t_.q_ref[size_t(k * m_.dof() + d)];
  const IkResult& r = ik_.solve(targets_, weights_, root0, q0_);
  grasps::GraspRecord g;
  g.hand = t_.hand;
  g.T_w = r.T_w.iso();
  g.q = r.q;
  g.method = "funco";
  if (rms) *rms = r.rms_error;
  return g;
}

IkFitSummary summarise_ik_fit(const std::vector<double>& rms) {
  IkFitSummary f;
  for (double r : rms) f.mean += r, f.max = std::max(f.max, r);
  if (!rms.empty()) f.mean /= double(rms.size());
  return f;
}

}  // namespace funco
