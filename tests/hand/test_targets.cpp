// Grasp targets: grasp -> x0 -> part positions -> IK recovers the grasp.
#include <gtest/gtest.h>

#include "datasets/hand/hand_registry.hpp"
#include "models/hand/ik.hpp"
#include "models/hand/targets.hpp"
#include "tests/support/support.hpp"

using namespace funco;
using Eigen::Vector3d, Eigen::VectorXd;

namespace {

void round_trip(const LoadedHand& h) {
  const HandModel& m = h.model;
  HandTensors ref = make_hand_tensors(m, h.functional, 4);
  FkWorkspace ws(m);
  std::mt19937_64 rng(5);
  IkSolver ik(m, h.functional);
  const double scale = 0.07;
  for (int t = 0; t < 5; ++t) {
    VectorXd q(m.dof());
    for (int d = 0; d < m.dof(); ++d) q[d] = m.lower[d] + (0.1 + 0.8 * uniform01(rng)) * (m.upper[d] - m.lower[d]);
    Pose T{Eigen::AngleAxisd(1 + uniform01(rng), Vector3d(1, 2, -1).normalized()).toRotationMatrix(), Vector3d(0.05, 0.1, -0.08)};
    GraspTarget g = grasp_target(m, h.functional, T, q, ws);
    std::vector<float> x(kSlots * kStateDim);
    int k = t % 4;
    target_to_x0(g, ref, k, scale, x.data());
    // x0 -> positions equals FK positions.
    auto pos = x_to_part_positions(x.data(), ref, k, scale, h.functional.right_handed);
    forward_kinematics(m, T, q, ws);
    std::vector<Vector3d> targets(h.functional.parts.size());
    std::vector<double> weights(targets.size(), 1.0);
    for (int s = 0; s < kSlots; ++s) {
      int pi = h.functional.slot_part[s];
      if (pi < 0) {
        EXPECT_TRUE(std::isnan(pos[s].x()));
        for (int c = 0; c < kStateDim; ++c) EXPECT_EQ(x[s * kStateDim + c], 0.f);
        continue;
      }
      const auto& p = h.functional.parts[pi];
      Vector3d fk = ws.link[p.frame_link] * p.local.t;
      EXPECT_LT((pos[s] - fk).norm(), 1e-5) << m.name << " " << p.name;
      targets[pi] = pos[s];
    }
    // The wrist residual is the wrist pose itself; others are small relative to the reference.
    Pose wrist = x_to_wrist_pose(x.data(), scale);
    EXPECT_LT((wrist.t - (ws.link[h.functional.parts[0].frame_link] * h.functional.parts[0].local).t).norm(), 1e-5);
    // IK from the generated wrist pose and q_ref realises the grasp.
    Pose root_guess = wrist * h.functional.parts[0].local.inverse();  // wrist frame link is the root here
    Eigen::VectorXd q_ref = Eigen::Map<const Eigen::VectorXf>(&ref.q_ref[k * m.dof()], m.dof()).cast<double>();
    const IkResult& r = ik.solve(targets, weights, root_guess, q_ref);
    EXPECT_LT(r.rms_error, 1e-3) << m.name << " after " << r.iterations << " iterations, trial " << t;
  }
}

}  // namespace

TEST(Targets, RoundTripThroughIkParametric) { round_trip(load_hand({}, "parametric")); }

TEST(Targets, RoundTripThroughIkRealHands) {
  FUNCO_REQUIRE_DATA();
  for (const char* name : {"allegro", "shadowhand", "barrett"}) round_trip(load_hand(test::data_dir(), name));
}
