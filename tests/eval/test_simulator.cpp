// Physical scenarios of the grasp simulator (docs/design.md §9 sanity anchors) with the parametric hand and a
// two-finger (index + thumb) variant, on analytic shapes. Grasps are constructed by FK + the object SDF.
#include <gtest/gtest.h>

#include "eval/simulator.hpp"
#include "pipeline/core/error.hpp"
#include "tests/eval/grasp_builder.hpp"

namespace funco::eval {
namespace {

using Eigen::Vector3d;
using test::close_fingers;
using test::make_parametric;
using test::palm_pose;

const std::vector<std::string> kAll = {"index", "middle", "ring", "thumb"};

struct Grasp {
  Pose T_w;
  Eigen::VectorXd q;
};

// Object on the palm (palm coordinates `centre`), every finger closed until it touches.
Grasp on_palm(const test::TestHand& h, const ContactShape& shape, const Vector3d& centre, const Vector3d& palm_x,
              const Vector3d& palm_y, const std::vector<std::string>& fingers = kAll) {
  Grasp g;
  g.T_w = palm_pose(centre, palm_x, palm_y);
  g.q = close_fingers(h.model, shape, g.T_w, Eigen::VectorXd::Zero(h.model.dof()).cwiseMax(h.model.lower), fingers);
  return g;
}

struct CubeGrasp : ::testing::Test {
  test::TestHand hand = make_parametric();
  std::shared_ptr<BoxShape> cube = std::make_shared<BoxShape>(Vector3d::Constant(0.04));
  // 4 cm cube resting on the palm, 1 mm gap, fingers wrapped over it.
  Grasp cube_grasp() { return on_palm(hand, *cube, Vector3d(0, 0.01 + 0.02 + 0.001, 0.06), Vector3d::UnitX(), Vector3d::UnitY()); }
};

TEST(Simulator, ClosingTargetsFollowTheFunctionalRoles) {
  auto h = make_parametric();
  Eigen::VectorXd q = 0.5 * (h.model.lower + h.model.upper), outer, inner;
  closing_targets(h.model, h.functional, q, 0.25, 0.15, outer, inner);
  int flex = 0;
  for (int d = 0; d < h.model.dof(); ++d) {
    bool abd = h.model.dof_names[d].find("_abd") != std::string::npos;
    EXPECT_EQ(h.functional.roles[d].abduction, abd) << h.model.dof_names[d];
    if (abd) {
      EXPECT_EQ(outer[d], q[d]);
      EXPECT_EQ(inner[d], q[d]);
      continue;
    }
    ++flex;
    // Parametric flexion joints close with positive angles: open limit = lower, closing limit = upper.
    EXPECT_EQ(h.functional.roles[d].closing_sign, 1);
    EXPECT_NEAR(outer[d], q[d] + 0.25 * (h.model.lower[d] - q[d]), 1e-15);
    EXPECT_NEAR(inner[d], q[d] + 0.15 * (h.model.upper[d] - q[d]), 1e-15);
  }
  EXPECT_EQ(flex, 12);
  Eigen::VectorXd bad(3);
  EXPECT_THROW(closing_targets(h.model, h.functional, bad, 0.25, 0.15, outer, inner), InputError);
}

TEST(Simulator, PowerGraspOnCylinderHolds) {
  auto h = make_parametric();
  auto shape = std::make_shared<CylinderShape>(0.025, 0.07);
  // Cylinder axis along the palm's x (the object z axis is mapped onto palm x).
  auto g = on_palm(h, *shape, Vector3d(0, 0.01 + 0.025 + 0.001, 0.065), Vector3d::UnitZ(), Vector3d::UnitX());
  GraspSimulator sim(h.model, h.functional, shape);
  auto r = sim.simulate(g.T_w, g.q);
  EXPECT_TRUE(r.success) << r.failure;
  EXPECT_LE(r.displacement, 0.02);
  EXPECT_GE(r.links_in_contact, 3);  // palm + finger links (sampled points penetrating at the end of closing)
  EXPECT_GT(r.contacts_final, 0);
  EXPECT_NEAR(r.simulated_seconds, 7.0, 1e-9);
}

TEST_F(CubeGrasp, PowerGraspOnCubeHoldsAndIsDeterministic) {
  auto g = cube_grasp();
  GraspSimulator sim(hand.model, hand.functional, cube);
  auto a = sim.simulate(g.T_w, g.q);
  EXPECT_TRUE(a.success) << a.failure;
  EXPECT_GE(a.links_in_contact, 4);
  auto b = sim.simulate(g.T_w, g.q);
  EXPECT_NEAR(a.displacement, b.displacement, 1e-9);
  EXPECT_LE((a.final_position - b.final_position).norm(), 1e-9);
  // Parallel evaluation gives the serial results.
  auto far = g;
  far.T_w.t -= far.T_w.R.col(1) * 0.05;
  auto batch = evaluate_grasps(sim, {{g.T_w, g.q}, {far.T_w, far.q}, {g.T_w, g.q}}, 2, "");
  ASSERT_EQ(batch.size(), 3u);
  EXPECT_NEAR(batch[0].displacement, a.displacement, 1e-9);
  EXPECT_NEAR(batch[2].displacement, a.displacement, 1e-9);
  EXPECT_FALSE(batch[1].success);
}

// Force reuse is exact; welding the held (abduction) joints instead of holding them by the stiff PD keeps the
// outcome and moves the object by at most a few mm.
TEST_F(CubeGrasp, ForceReuseIsExactAndWeldingHeldJointsKeepsTheOutcome) {
  auto g = cube_grasp();
  for (int d = 0; d < hand.model.dof(); ++d)
    if (hand.functional.roles[d].abduction) g.q[d] = 0.3 * hand.model.upper[d];  // spread fingers: held off zero
  SimOptions no_reuse, pd;
  no_reuse.reuse_body_forces = false;
  pd.weld_held_joints = false;
  auto a = GraspSimulator(hand.model, hand.functional, cube).simulate(g.T_w, g.q);
  auto b = GraspSimulator(hand.model, hand.functional, cube, no_reuse).simulate(g.T_w, g.q);
  auto c = GraspSimulator(hand.model, hand.functional, cube, pd).simulate(g.T_w, g.q);
  // Spread after closing, the index tip ends ~5 mm inside the cube: the protocol's verdict is what is compared.
  ASSERT_TRUE(a.held) << a.protocol_failure;
  EXPECT_EQ(a.displacement, b.displacement);
  EXPECT_EQ(a.final_position, b.final_position);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_TRUE(c.held) << c.protocol_failure;
  EXPECT_LE((a.final_position - c.final_position).norm(), 3e-3);
}

TEST_F(CubeGrasp, AnOpenHandBesideTheObjectFails) {
  auto g = cube_grasp();
  g.T_w.t -= g.T_w.R.col(1) * 0.05;  // move the hand 5 cm back along the palm normal, fingers open
  g.q = Eigen::VectorXd::Zero(hand.model.dof()).cwiseMax(hand.model.lower);
  GraspSimulator sim(hand.model, hand.functional, cube);
  auto r = sim.simulate(g.T_w, g.q);
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.held);
  EXPECT_EQ(r.failure, "displaced");
  EXPECT_EQ(r.penetration, 0);
  EXPECT_EQ(r.contacts_after_closing, 0);
  EXPECT_GT(r.displacement, 0.5);
  // With the fingers still wrapped as they were, the curled fingertips now lie ~1 cm inside the cube's near side:
  // not a valid grasp, whatever the protocol says.
  auto curled = cube_grasp();
  curled.T_w = g.T_w;
  auto c = sim.simulate(curled.T_w, curled.q);
  EXPECT_EQ(c.failure, "penetration");
  EXPECT_GT(c.penetration, 0.005);
}

TEST_F(CubeGrasp, FreeObjectFollowsTheDisturbanceSchedule) {
  // Hand far away: the object only feels the six 1 s pushes of a = 0.5 m/s^2. Per axis: 0.5 a during its
  // push, 2 a coasting for 2 s, 0.5 a while the opposite push brakes it to rest -> 3 a = 1.5 m on every axis.
  Pose T_w = palm_pose(Vector3d(0, 1.0, 0), Vector3d::UnitX(), Vector3d::UnitY());
  GraspSimulator sim(hand.model, hand.functional, cube);
  auto r = sim.simulate(T_w, Eigen::VectorXd::Zero(hand.model.dof()));
  EXPECT_FALSE(r.success);
  EXPECT_NEAR(r.closing_displacement, 0, 1e-12);
  // CPodes at accuracy 1e-3 (relative error control) drifts a few mm over 1.5 m of free flight.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.final_position[k], 1.5, 0.015) << k;
  EXPECT_LE((r.final_rotation - Eigen::Matrix3d::Identity()).norm(), 1e-6);
}

TEST_F(CubeGrasp, BallisticEndMatchesTheIntegratedFreeFlight) {
  // Hand 5 cm back: the fingers (starting ~1 cm inside: an invalid grasp, so the verdicts checked here are the
  // protocol's) flick the cube, which then spins away under the pushes. The closed-form end
  // (COM parabola + RK4 torque-free rotation) must agree with CPodes integrating the same flight to the end.
  // At accuracy 1e-3 the flick itself is chaotic and CPodes' free flight drifts (it rotates by ~0.3 wrongly
  // over 6 s), so the exact comparison runs at accuracy 1e-6, where both paths see the same flick.
  auto g = cube_grasp();
  g.T_w.t -= g.T_w.R.col(1) * 0.05;
  SimOptions on, off;
  on.accuracy = off.accuracy = 1e-6;
  off.ballistic_exit = false;
  GraspSimulator fast(hand.model, hand.functional, cube, on), full(hand.model, hand.functional, cube, off);
  auto a = fast.simulate(g.T_w, g.q), b = full.simulate(g.T_w, g.q);
  EXPECT_EQ(a.protocol_failure, "displaced");
  EXPECT_EQ(b.protocol_failure, "displaced");
  EXPECT_GT(a.ballistic_from, 0.0);
  EXPECT_LT(a.ballistic_from, 7.0);
  EXPECT_TRUE(std::isnan(b.ballistic_from));
  EXPECT_NEAR(a.simulated_seconds, 7.0, 1e-9);
  EXPECT_LE((a.final_position - b.final_position).norm(), 3e-3);
  EXPECT_NEAR(a.displacement, b.displacement, 3e-3);
  EXPECT_LE((a.final_rotation - b.final_rotation).norm(), 5e-3);
  EXPECT_LE((a.final_rotation * a.final_rotation.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_EQ(a.contacts_after_closing, b.contacts_after_closing);
  EXPECT_EQ(a.contacts_final, 0);
  // At the protocol accuracy: the same outcome, and a held grasp never goes ballistic.
  GraspSimulator proto(hand.model, hand.functional, cube);
  auto c = proto.simulate(g.T_w, g.q);
  EXPECT_EQ(c.protocol_failure, "displaced");
  EXPECT_TRUE(std::isfinite(c.ballistic_from));
  auto held = proto.simulate(cube_grasp().T_w, cube_grasp().q);
  EXPECT_TRUE(held.success) << held.failure;
  EXPECT_TRUE(std::isnan(held.ballistic_from));
}

TEST(Simulator, OnlyOneFingerTouchingFails) {
  ParametricHandSpec spec;
  spec.fingers = 1;
  spec.thumb = false;
  auto h = make_parametric(spec);
  auto ball = std::make_shared<SphereShape>(0.015);
  // Ball beyond the palm in the finger's curling path: the finger reaches it, nothing opposes it.
  auto g = on_palm(h, *ball, Vector3d(0, 0.035, 0.16), Vector3d::UnitX(), Vector3d::UnitY(), {"index"});
  auto sub = test::subtree(h.model, h.model.link_index("index_proximal"));
  ASSERT_GE(test::links_penetration(h.model, *ball, g.T_w, g.q, sub), 0) << "constructed grasp does not touch";
  GraspSimulator sim(h.model, h.functional, ball);
  EXPECT_LT(sim.penetration(g.T_w, Eigen::VectorXd::Zero(h.model.dof())), 1e-12);  // open hand is clear
  auto r = sim.simulate(g.T_w, g.q);
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.held);  // the protocol's own verdict: closed 0.05 rad past touch per joint, the finger is also too deep
  EXPECT_EQ(r.protocol_failure, "displaced");
}

TEST(Simulator, FingertipPinchOnSmallBoxHolds) {
  ParametricHandSpec spec;
  spec.fingers = 1;  // two-finger variant: index + thumb
  auto h = make_parametric(spec);
  auto p = test::fingertip_pinch(h.model, 0.03, spec.finger_radius);
  double size = p.tip_gap - 2 * spec.finger_radius + 0.001;  // 0.5 mm overlap per tip at q
  auto box = std::make_shared<BoxShape>(Vector3d(size, 0.012, 0.012), 0.002);
  GraspSimulator sim(h.model, h.functional, box);
  auto r = sim.simulate(p.T_w, p.q);
  EXPECT_TRUE(r.success) << r.failure;
  EXPECT_GE(r.links_in_contact, 2);
  // Only the two tips' digits touch: no palm contact in a pinch.
  EXPECT_LT(r.contacts_after_closing, sim.sample_count());
}

TEST_F(CubeGrasp, NanInputIsAFailureWithAReason) {
  auto g = cube_grasp();
  GraspSimulator sim(hand.model, hand.functional, cube);
  Eigen::VectorXd q = g.q;
  q[2] = NAN;
  auto r = sim.simulate(g.T_w, q);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.failure, "nan input");
  Pose T = g.T_w;
  T.t.x() = INFINITY;
  EXPECT_EQ(sim.simulate(T, g.q).failure, "nan input");
  EXPECT_FALSE(sim.simulate(g.T_w, Eigen::VectorXd::Zero(3)).success);
}

TEST_F(CubeGrasp, ExplodingStateIsAFailureWithAReason) {
  auto g = cube_grasp();
  g.T_w.t -= g.T_w.R.col(1) * 0.05;
  SimOptions opt;
  opt.disturb_accel = 100;  // the free object is 300 m away at the end: far past explode_distance
  GraspSimulator sim(hand.model, hand.functional, cube, opt);
  auto r = sim.simulate(g.T_w, g.q);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.protocol_failure, "exploded");  // the fingers start inside the cube: failure is "penetration"
  EXPECT_LT(r.simulated_seconds, 7.0);
}

TEST_F(CubeGrasp, AHandOneCentimetreInsideFailsTheValidityRuleButIsSimulated) {
  auto g = cube_grasp();
  Pose deep = g.T_w;
  deep.t += deep.R.col(1) * 0.01;  // palm pushed 1 cm into the cube
  SimOptions filter;
  filter.filter_mode = true;
  GraspSimulator sim(hand.model, hand.functional, cube, filter);
  auto r = sim.simulate(deep, g.q);
  EXPECT_EQ(r.failure, "penetration");
  EXPECT_EQ(r.protocol_failure, "not simulated");  // the filter does not simulate what cannot count
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.held);
  EXPECT_GT(r.penetration, 0.009);
  EXPECT_EQ(r.simulated_seconds, 0.0);
  // The paper's protocol (validate mode) simulates it and records whether it held; success needs both.
  auto v = GraspSimulator(hand.model, hand.functional, cube).simulate(deep, g.q);
  EXPECT_EQ(v.failure, "penetration");
  EXPECT_FALSE(v.success);
  EXPECT_GT(v.simulated_seconds, 0.5);
  EXPECT_EQ(v.penetration, r.penetration);
  EXPECT_FALSE(v.penetration_link.empty());
  // The depth is the one of the real surfaces, independent of the contact samples, and >= theirs up to the
  // covering radius.
  EXPECT_GE(v.penetration + sim.options().depth_resolution, sim.penetration(deep, g.q));
  // The same grasp at its constructed pose is valid.
  auto ok = GraspSimulator(hand.model, hand.functional, cube).simulate(g.T_w, g.q);
  EXPECT_LE(ok.penetration, sim.options().max_penetration);
  EXPECT_NE(ok.failure, "penetration");
}

TEST_F(CubeGrasp, CpuBudget) {
  auto g = cube_grasp();
  SimOptions opt;
  opt.cpu_budget = 1e-3;
  GraspSimulator quick(hand.model, hand.functional, cube, opt);
  auto t = quick.simulate(g.T_w, g.q);
  EXPECT_EQ(t.failure, "timeout");
  EXPECT_LT(t.simulated_seconds, 7.0);
}

TEST(Simulator, MismatchedFunctionalHandIsAnInputError) {
  auto h = make_parametric();
  ParametricHandSpec two;
  two.fingers = 1;
  auto other = make_parametric(two);
  EXPECT_THROW(GraspSimulator(h.model, other.functional, std::make_shared<SphereShape>(0.03)), InputError);
}

}  // namespace
}  // namespace funco::eval
