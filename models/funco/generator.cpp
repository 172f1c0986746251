#include "models/funco/generator.hpp"

#include <chrono>
#include <stdexcept>

#include "models/funco/object_input.hpp"

namespace funco::model {

namespace {
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

Generator::Generator(const FuncoModel& model, const nn::VqVae& vqvae, const HandModel& hand, const FunctionalHand& fh,
                     const HandTensors& tensors)
    : model_(model), vq_(vqvae), m_(hand), fh_(fh), t_(tensors), input_(make_hand_input(tensors, model.config())),
      sched_(model.config()), ik_(hand, fh) {
  if (tensors.dof != hand.dof() || tensors.valid_count() != fh.valid_parts())
    throw std::invalid_argument("Generator: hand tensors of '" + tensors.hand + "' do not match the hand model");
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

grasps::GraspRecord Generator::realise(const float* x0, int k, double scale, double* rms) {
  std::vector<Eigen::Vector3d> pos = x_to_part_positions(x0, t_, k, scale, t_.right_handed);
  std::vector<Eigen::Vector3d> targets(fh_.parts.size());
  std::vector<double> weights(fh_.parts.size(), 1.0);
  for (size_t p = 0; p < fh_.parts.size(); ++p) targets[p] = pos[size_t(part_slot_[p])];
  Pose wrist = x_to_wrist_pose(x0, scale);
  Pose root0 = wrist * wrist_at_ref_[size_t(k)].inverse();  // root pose that puts the wrist part there at q_ref
  Eigen::VectorXd q0(m_.dof());
  for (int d = 0; d < m_.dof(); ++d) q0[d] = t_.q_ref[size_t(k * m_.dof() + d)];
  const IkResult& r = ik_.solve(targets, weights, root0, q0);
  grasps::GraspRecord g;
  g.hand = t_.hand;
  g.T_w = r.T_w.iso();
  g.q = r.q;
  g.method = "funco";
  if (rms) *rms = r.rms_error;
  return g;
}

Generated Generator::generate(const Tensor& cloud, double object_scale, const std::string& object_name, int64_t n,
                              uint64_t seed) {
  if (n < 1) throw std::invalid_argument("Generator: n must be >= 1");
  Generated out;
  nn::Rng rng(seed);
  auto t0 = std::chrono::steady_clock::now();
  Conditioning cond;
  {
    nn::NoGradGuard ng;
    ObjectInput obj = make_object_input(vq_, cloud, object_scale);
    std::vector<RowSpec> rows;
    for (int64_t i = 0; i < n; ++i) {
      RowSpec r{0, int(rng.randint(t_.references)), obj.conditioning, obj.centres, obj.scale};
      out.reference.push_back(r.reference);
      rows.push_back(r);
    }
    cond = model_.condition({&input_}, rows);
  }
  out.timing.encode = since(t0);
  t0 = std::chrono::steady_clock::now();
  Tensor x = ddim_sample(model_, sched_, cond, rng).contiguous();
  out.timing.diffusion = since(t0);
  t0 = std::chrono::steady_clock::now();
  for (int64_t i = 0; i < n; ++i) {
    std::array<float, kSlots * kStateDim> xi;
    std::copy_n(x.data() + i * kSlots * kStateDim, kSlots * kStateDim, xi.begin());
    double rms = 0;
    grasps::GraspRecord g = realise(xi.data(), out.reference[size_t(i)], object_scale, &rms);
    g.object = object_name;
    g.seed = int64_t(seed);
    out.records.push_back(std::move(g));
    out.ik_rms.push_back(rms);
    out.x0.push_back(xi);
  }
  out.timing.ik = since(t0);
  return out;
}

}  // namespace funco::model
