// IK recovers known configurations from their own part positions.
#include <gtest/gtest.h>

#include "datasets/hand/hand_registry.hpp"
#include "models/hand/ik.hpp"
#include "tests/support/support.hpp"

using namespace funco;
using Eigen::Vector3d, Eigen::VectorXd;

namespace {

// Returns the worst RMS error over a few random grasps, solved from a perturbed wrist and q_ref.
double worst_recovery(const LoadedHand& h, int trials, uint64_t seed) {
  const HandModel& m = h.model;
  IkSolver ik(m, h.functional);
  FkWorkspace ws(m);
  std::mt19937_64 rng(seed);
  double worst = 0;
  for (int t = 0; t < trials; ++t) {
    VectorXd q(m.dof());
    for (int d = 0; d < m.dof(); ++d) q[d] = m.lower[d] + (0.1 + 0.8 * uniform01(rng)) * (m.upper[d] - m.lower[d]);
    Vector3d axis(uniform01(rng) - 0.5, uniform01(rng) - 0.5, uniform01(rng) - 0.5);
    Pose T{Eigen::AngleAxisd(2 * uniform01(rng), axis.normalized()).toRotationMatrix(), Vector3d(0.1, -0.05, 0.08)};
    forward_kinematics(m, T, q, ws);
    std::vector<Vector3d> targets;
    for (auto& p : h.functional.parts) targets.push_back(ws.link[p.frame_link] * p.local.t);
    std::vector<double> weights(targets.size(), 1.0);
    // Start 2 cm and ~10 degrees off, from a reference configuration.
    Pose start{Eigen::AngleAxisd(0.17, Vector3d(0, 0, 1)).toRotationMatrix() * T.R, T.t + Vector3d(0.02, 0, -0.01)};
    const IkResult& r = ik.solve(targets, weights, start, sample_reference_config(m, rng));
    worst = std::max(worst, r.rms_error);
    for (int d = 0; d < m.dof(); ++d) {
      EXPECT_GE(r.q[d], m.lower[d] - 0.05) << m.name;
      EXPECT_LE(r.q[d], m.upper[d] + 0.05) << m.name;
    }
  }
  return worst;
}

}  // namespace

TEST(Ik, RecoversParametricHandConfigurations) {
  EXPECT_LT(worst_recovery(load_hand({}, "parametric"), 10, 1), 1e-3);
}

TEST(Ik, RecoversRealHandConfigurations) {
  FUNCO_REQUIRE_DATA();
  for (const char* name : {"allegro", "barrett", "shadowhand", "leaphand", "revo2"})
    EXPECT_LT(worst_recovery(load_hand(test::data_dir(), name), 5, 2), 1e-3) << name;
}

TEST(Ik, ZeroWeightPartsAreIgnoredAndLimitsHold) {
  LoadedHand h = load_hand({}, "parametric");
  IkSolver ik(h.model, h.functional);
  FkWorkspace ws(h.model);
  forward_kinematics(h.model, Pose::identity(), h.functional.q_canon, ws);
  std::vector<Vector3d> targets;
  for (auto& p : h.functional.parts) targets.push_back(ws.link[p.frame_link] * p.local.t);
  std::vector<double> weights(targets.size(), 1.0);
  int tip = h.functional.slot_part[slot_index("index_tip")];
  targets[tip] += Vector3d(0, 0, 0.5);  // unreachable: the fingers would have to stretch
  weights[tip] = 0;
  const IkResult& r = ik.solve(targets, weights, Pose::identity(), h.functional.q_canon);
  EXPECT_LT(r.rms_error, 1e-6);
  weights[tip] = 1;
  const IkResult& r2 = ik.solve(targets, weights, Pose::identity(), h.functional.q_canon);
  EXPECT_GT(r2.rms_error, 0.01);
  for (int d = 0; d < h.model.dof(); ++d) EXPECT_LE(r2.q[d], h.model.upper[d] + 0.1);
}
