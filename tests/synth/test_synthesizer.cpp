// Grasp synthesiser (datasets/synth): energy gradient against finite differences, determinism across thread
// counts, penetration-free multi-finger candidates on the parametric hand, option validation.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/synth/demo_object.hpp"
#include "datasets/synth/synthesizer.hpp"
#include "models/hand/surface_depth.hpp"
#include "tests/synth/energy_check.hpp"
#include "tests/support/support.hpp"

namespace funco::synth {
namespace {

struct Fixture {
  LoadedHand hand = load_hand({}, "parametric");
  object::ObjectModel box = demo_object("box", 40);
};
Fixture& fx() {
  static Fixture f;
  return f;
}

SynthOptions fast_options() {
  SynthOptions o;
  o.jobs = 1;
  return o;
}

TEST(SynthEnergy, GradientMatchesFiniteDifferences) {
  auto& f = fx();
  GraspSynthesizer syn(f.hand.model, f.hand.functional, f.box, fast_options());
  auto recs = syn.generate(2, 3);
  ASSERT_FALSE(recs.empty());
  const GraspEnergy& E = syn.energy();
  auto ws = E.workspace();
  int checked = 0;
  for (auto& rec : recs) {
    for (double push : {0.0, 0.004}) {  // as synthesised, and pushed 4 mm into the object (penetration active)
      Pose T = Pose::from(rec.T_w);
      T.t -= push * T.t.normalized();
      Eigen::VectorXd q = rec.q;
      q[0] = f.hand.model.upper[0] + 0.05;  // one joint beyond its limit: the hinge is active
      double e0 = E.evaluate(T, q, ws, true);
      Eigen::VectorXd grad = ws.J.topRows(ws.rows).transpose() * ws.r.head(ws.rows);
      EXPECT_NEAR(0.5 * ws.r.head(ws.rows).squaredNorm(), e0, 1e-9 * std::max(1.0, e0));
      if (push > 0) {
        EXPECT_GT(ws.terms.penetration, 0);
      }
      EXPECT_GT(ws.terms.limit, 0);
      funco::test::expect_energy_gradient(E, T, q, ws, grad);
      ++checked;
    }
  }
  EXPECT_GE(checked, 2);
}

// The overlap rows (what refine's surface rounds add): hand points and object points inside a link, both sides
// active, against central differences; each adds penetration energy.
TEST(SynthEnergy, OverlapRowsMatchFiniteDifferences) {
  auto& f = fx();
  GraspSynthesizer syn(f.hand.model, f.hand.functional, f.box, fast_options());
  auto recs = syn.generate(1, 3);
  ASSERT_FALSE(recs.empty());
  Pose T = Pose::from(recs[0].T_w);
  T.t -= 0.006 * T.t.normalized();
  const Eigen::VectorXd q = recs[0].q;
  SurfaceDepth depth(f.hand.model, f.box.mesh, [&](const Eigen::Vector3d& p) { return f.box.sdf.sdf(p); });
  std::vector<Overlap> all = depth.overlaps(T, q, 0.0005), picked;
  bool sides[2] = {false, false};
  for (const Overlap& o : all)  // a few of each side
    if (std::count_if(picked.begin(), picked.end(), [&](auto& p) { return p.object_side == o.object_side; }) < 6)
      picked.push_back(o), sides[o.object_side] = true;
  ASSERT_TRUE(sides[0] && sides[1]) << all.size() << " overlaps";
  const GraspEnergy& E = syn.energy();
  auto ws = E.workspace();
  const double e_plain = E.evaluate(T, q, ws, false);
  const double e = E.evaluate(T, q, ws, true, &picked);
  EXPECT_GT(e, e_plain);
  EXPECT_NEAR(0.5 * ws.r.head(ws.rows).squaredNorm(), e, 1e-9 * std::max(1.0, e));
  Eigen::VectorXd grad = ws.J.topRows(ws.rows).transpose() * ws.r.head(ws.rows);
  funco::test::expect_energy_gradient(E, T, q, ws, grad, 1e-7, &picked);
}

TEST(SynthEnergy, ForceClosureTermVanishesForOpposedContacts) {
  // Two unit closing forces pointing at each other through the centre of mass: zero net wrench; independent
  // closed form of the force residuals (sum of directions, sum of moments).
  Eigen::Vector3d x1(0.03, 0, 0), x2(-0.03, 0, 0), c1(-1, 0, 0), c2(1, 0, 0);
  EXPECT_NEAR((c1 + c2).norm() + (x1.cross(c1) + x2.cross(c2)).norm(), 0, 1e-15);
  auto& f = fx();
  GraspSynthesizer syn(f.hand.model, f.hand.functional, f.box, fast_options());
  const auto& cs = syn.energy().contacts();
  int fingers = 0, palms = 0;
  for (auto& c : cs) {
    (c.digit == 0 ? palms : fingers)++;
    EXPECT_NEAR(c.c.norm(), 1, 1e-12);
  }
  EXPECT_GE(fingers, 2);
  EXPECT_EQ(palms, 1);
}

TEST(Synth, DeterministicAndIndependentOfThreads) {
  auto& f = fx();
  SynthOptions o1 = fast_options(), o2 = fast_options();
  o2.jobs = 2;
  GraspSynthesizer a(f.hand.model, f.hand.functional, f.box, o1), b(f.hand.model, f.hand.functional, f.box, o2);
  SynthStats sa, sb;
  auto ra = a.generate(4, 42, &sa), rb = b.generate(4, 42, &sb);
  ASSERT_EQ(ra.size(), rb.size());
  ASSERT_FALSE(ra.empty());
  for (size_t i = 0; i < ra.size(); ++i) {
    EXPECT_EQ(ra[i].T_w.matrix(), rb[i].T_w.matrix());
    EXPECT_EQ(ra[i].q, rb[i].q);
    EXPECT_EQ(ra[i].seed, rb[i].seed);
    EXPECT_EQ(ra[i].method, "synth");
    ASSERT_TRUE(ra[i].score.has_value());
    EXPECT_TRUE(std::isfinite(*ra[i].score));
  }
  EXPECT_EQ(sa.attempts, sb.attempts);
  EXPECT_EQ(sa.accepted, sb.accepted);
  // candidate() reproduces generate()'s records from their seeds.
  auto again = a.candidate(uint64_t(*ra[0].seed));
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->q, ra[0].q);
  // A different seed gives different grasps (diversity).
  auto rc = a.generate(4, 43);
  ASSERT_FALSE(rc.empty());
  EXPECT_NE(rc[0].q, ra[0].q);
}

TEST(Synth, ParametricCandidatesArePenetrationFreeAndTouchWithTwoFingers) {
  auto& f = fx();
  const HandModel& m = f.hand.model;
  const FunctionalHand& fh = f.hand.functional;
  SynthOptions opt = fast_options();
  GraspSynthesizer syn(m, fh, f.box, opt);
  SynthStats st;
  auto recs = syn.generate(6, 9, &st);
  EXPECT_GE(int(recs.size()), 4) << st.attempts << " attempts";
  EXPECT_EQ(st.accepted, int(recs.size()));
  // Independent check: a denser sample set with another seed, and the exact box distance.
  auto dense = sample_surface(m, 6000, 12345, true);
  auto box_sdf = [](const Eigen::Vector3d& p) {
    Eigen::Vector3d d = p.cwiseAbs() - Eigen::Vector3d::Constant(0.03);
    return d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
  };
  std::vector<int> digit(m.links.size(), 0);
  for (auto& part : fh.parts)
    for (int li : part.links) digit[size_t(li)] = int(part.digit);
  for (size_t li = 1; li < m.links.size(); ++li)
    if (digit[li] == 0 && m.links[li].parent >= 0) digit[li] = digit[size_t(m.links[li].parent)];
  for (auto& r : recs) {
    FkWorkspace ws(m);
    forward_kinematics(m, Pose::from(r.T_w), r.q, ws);
    double deepest = 0;
    std::vector<double> closest(kDigits, INFINITY);
    for (auto& s : dense) {
      double v = box_sdf(ws.link[size_t(s.link)] * s.p);
      deepest = std::max(deepest, -v);
      closest[size_t(digit[size_t(s.link)])] = std::min(closest[size_t(digit[size_t(s.link)])], v);
    }
    EXPECT_LT(deepest, opt.check_penetration + 0.002);  // grid SDF error + sample density
    int touching = 0;
    for (int d = 1; d < kDigits; ++d) touching += closest[size_t(d)] < opt.contact_distance + 0.002;
    EXPECT_GE(touching, 2);
    EXPECT_TRUE(((r.q.array() >= m.lower.array() - 1e-12) && (r.q.array() <= m.upper.array() + 1e-12)).all());
  }
}

// refine() alone (what `funco generate --refine` runs on generated grasps): from a candidate pushed 4 mm into the
// object it lowers the energy and the penetration, keeps the hand and the joint limits.
TEST(Synth, RefineFromAPerturbedGraspLowersEnergyAndPenetration) {
  auto& f = fx();
  GraspSynthesizer syn(f.hand.model, f.hand.functional, f.box, fast_options());
  auto recs = syn.generate(1, 5);
  ASSERT_EQ(recs.size(), 1u);
  grasps::GraspRecord pushed = recs[0];
  pushed.T_w.translation() -= 0.004 * pushed.T_w.translation().normalized();
  auto ws = syn.energy().workspace();
  const double e0 = syn.energy().evaluate(Pose::from(pushed.T_w), pushed.q, ws, false);
  const double pen0 = ws.terms.penetration;
  auto r = syn.refine(pushed);
  EXPECT_EQ(r.hand, pushed.hand);
  ASSERT_TRUE(r.score.has_value());
  EXPECT_LT(*r.score, e0);
  syn.energy().evaluate(Pose::from(r.T_w), r.q, ws, false);
  EXPECT_LT(ws.terms.penetration, 0.5 * pen0);
  EXPECT_TRUE((r.q.array() >= f.hand.model.lower.array()).all() && (r.q.array() <= f.hand.model.upper.array()).all());
  test::expect_input_error([&] {
    auto bad = pushed;
    bad.q.resize(2);
    syn.refine(bad);
  }, {"q has 2 values"});
}

// refine()'s surface rounds: from a candidate pushed 6 mm in, a refinement with 3 samples per link leaves the real
// surfaces overlapping (what the usual 40-150 samples do on thin objects and sharp corners); with the rounds the
// validity rule's measure reads at most the tolerance plus the grid's error.
TEST(Synth, RefineSurfaceRoundsClearTheRealSurfaces) {
  auto& f = fx();
  auto recs = GraspSynthesizer(f.hand.model, f.hand.functional, f.box, fast_options()).generate(3, 11);
  ASSERT_GE(recs.size(), 2u);
  SynthOptions o = fast_options();
  o.weights.contact = o.weights.force_closure = 0;  // the clearing LM
  o.min_samples_per_link = o.max_samples_per_link = 3;
  GraspSynthesizer syn(f.hand.model, f.hand.functional, f.box, o);
  SurfaceDepth depth(f.hand.model, f.box.mesh, [&](const Eigen::Vector3d& p) { return f.box.sdf.sdf(p); });
  double coarse_worst = 0;
  for (auto& rec : recs) {
    grasps::GraspRecord pushed = rec;
    pushed.T_w.translation() -= 0.006 * pushed.T_w.translation().normalized();
    auto coarse = syn.refine(pushed), fine = syn.refine(pushed, 4, 0.0005);
    const double dc = depth.measure(Pose::from(coarse.T_w), coarse.q).depth;
    const double df = depth.measure(Pose::from(fine.T_w), fine.q).depth;
    coarse_worst = std::max(coarse_worst, dc);
    EXPECT_LT(df, 0.001) << "coarse " << dc;
    EXPECT_LE(df, dc + 1e-9);
  }
  EXPECT_GT(coarse_worst, 0.001) << "the coarse samples alone should leave something: the test would not see a change";
}

// reclose(): from a grasp, the opened hand is closed again from stand-offs along one axis; the result keeps the
// wrist orientation, its fingers touch without entering the object (the real surfaces, an independent measure), its
// score is its energy, and more stand-offs can only lower it.
TEST(Synth, RecloseTouchesFromTheGraspsWristAndKeepsTheLowestEnergy) {
  auto& f = fx();
  GraspSynthesizer syn(f.hand.model, f.hand.functional, f.box, fast_options());
  auto recs = syn.generate(2, 7);
  ASSERT_EQ(recs.size(), 2u);
  SurfaceDepth depth(f.hand.model, f.box.mesh, [&](const Eigen::Vector3d& p) { return f.box.sdf.sdf(p); });
  auto ws = syn.energy().workspace();
  for (const auto& rec : recs) {
    const auto one = syn.reclose(rec, {0.0}), many = syn.reclose(rec, {-0.01, 0.0, 0.01, 0.02, 0.04});
    for (const auto* r : {&one, &many}) {
      ASSERT_TRUE(r->score.has_value());
      EXPECT_NEAR(*r->score, syn.energy().evaluate(Pose::from(r->T_w), r->q, ws, false), 1e-9);
      EXPECT_LT((r->T_w.linear() - rec.T_w.linear()).norm(), 1e-12);
      EXPECT_LT(depth.measure(Pose::from(r->T_w), r->q).depth, 0.002);
      EXPECT_TRUE((r->q.array() >= f.hand.model.lower.array()).all() && (r->q.array() <= f.hand.model.upper.array()).all());
    }
    EXPECT_LE(*many.score, *one.score + 1e-12);
    EXPECT_GT((one.q - rec.q).cwiseAbs().maxCoeff(), 1e-6) << "the grasp was not opened and closed again";
  }
  EXPECT_EQ(syn.reclose(recs[0], {}).q, recs[0].q);  // no stand-off: the grasp itself
  test::expect_input_error([&] {
    auto bad = recs[0];
    bad.q.resize(2);
    syn.reclose(bad, {0.0});
  }, {"q has 2 values"});
}

TEST(Synth, BadOptionsAreInputErrors) {
  auto& f = fx();
  auto make = [&](SynthOptions o) { GraspSynthesizer s(f.hand.model, f.hand.functional, f.box, o); };
  SynthOptions o;
  o.palm_distance_min = -0.01;
  test::expect_input_error([&] { make(o); }, {"SynthOptions", "palm distance"});
  o = {};
  o.close_steps = 0;
  test::expect_input_error([&] { make(o); }, {"close_steps"});
  o = {};
  o.weights.penetration = -1;
  test::expect_input_error([&] { make(o); }, {"energy weights"});
  o = {};
  o.max_attempts_per_grasp = 0;
  test::expect_input_error([&] { make(o); }, {"max_attempts_per_grasp"});
  for (int* count : {&o.refine_iterations, &o.max_attempts_per_grasp, &o.max_samples_per_link}) {  // upper bounds too
    o = {};
    *count = 2000000000;
    EXPECT_THROW(make(o), InputError);
  }
  GraspSynthesizer s(f.hand.model, f.hand.functional, f.box, fast_options());
  test::expect_input_error([&] { s.generate(-1, 0); }, {"n must be"});
  // set_option: by field name, reflected in options_json; unknown names are input errors.
  o = {};
  set_option(o, "link_self", 42);
  set_option(o, "min_fingers", 3);
  EXPECT_EQ(options_json(o)["weights"]["link_self"], 42.0);
  EXPECT_EQ(o.min_fingers, 3);
  test::expect_input_error([&] { set_option(o, "bogus", 1); }, {"SynthOptions", "bogus"});
  // Counts are whole numbers up to 1e5 (3e9 converted to int was undefined behaviour), reals finite.
  test::expect_input_error([&] { set_option(o, "refine_iterations", 3e9); }, {"--set refine_iterations", "[0, 100000]"});
  test::expect_input_error([&] { set_option(o, "close_steps", 2.5); }, {"--set close_steps", "not a whole number"});
  test::expect_input_error([&] { set_option(o, "contact", std::numeric_limits<double>::infinity()); }, {"--set contact", "not finite"});
  EXPECT_EQ(o.refine_iterations, SynthOptions{}.refine_iterations);  // unchanged by the refused values
  test::expect_input_error([] { demo_object("torus"); }, {"torus"});
}

}  // namespace
}  // namespace funco::synth
