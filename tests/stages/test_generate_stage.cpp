// The generate stage without the data folder: a session that loads the checkpoint once gives the same grasps as
// one-off runs, for an analytic object and for a point-cloud file; bad options name the problem.
#include <gtest/gtest.h>

#include <fstream>

#include "models/funco/checkpoint.hpp"
#include "models/funco/config.hpp"
#include "models/funco/model.hpp"
#include "models/funco/object_input.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "datasets/synth/demo_object.hpp"
#include "datasets/synth/synthesizer.hpp"
#include "eval/contact_shape.hpp"
#include "eval/simulator.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/generate.hpp"
#include "tests/support/support.hpp"

using namespace funco;
namespace fs = std::filesystem;

namespace {

bool same(const std::vector<grasps::GraspRecord>& a, const std::vector<grasps::GraspRecord>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].hand != b[i].hand || a[i].object != b[i].object || !a[i].T_w.isApprox(b[i].T_w, 0) || a[i].q != b[i].q)
      return false;
  return true;
}

}  // namespace

TEST(GenerateStage, ASessionMatchesOneOffRunsAndReusesItsLoads) {
  fs::path dir = make_temp_dir("generate_stage");
  model::FuncoModel net(model::tiny_config());
  nn::VqVae vq(nn::VqVaeConfig{});
  model::save_funco_checkpoint(dir / "tiny.ckpt", net, vq);
  {
    std::ofstream cloud(dir / "ball.xyz");
    nn::Tensor c = model::sphere_cloud(300, 0.04f);
    for (int64_t i = 0; i < c.size(0); ++i) cloud << c.data()[i * 3] << ' ' << c.data()[i * 3 + 1] << ' ' << c.data()[i * 3 + 2] << '\n';
  }
  GenerateOptions box;
  box.hand = "parametric", box.object = "shape+box", box.n = 3, box.seed = 5, box.ckpt = dir / "tiny.ckpt", box.jobs = 1;
  GenerateOptions ball = box;
  ball.object.clear(), ball.cloud = dir / "ball.xyz", ball.seed = 6;

  GenerateSession session(dir / "cache", {}, dir / "tiny.ckpt", 1);
  GenerateResult a1 = session.run(box), b1 = session.run(ball), a2 = session.run(box);
  ASSERT_EQ(a1.grasps.size(), 3u);
  EXPECT_TRUE(same(a1.grasps, a2.grasps)) << "the same options twice in one session";
  EXPECT_TRUE(same(a1.grasps, run_generate_stage(dir / "cache", {}, box).grasps));
  EXPECT_TRUE(same(b1.grasps, run_generate_stage(dir / "cache", {}, ball).grasps));
  EXPECT_EQ(a1.grasps[0].object, "shape+box");
  EXPECT_EQ(b1.grasps[0].object, "cloud+ball");
  EXPECT_NEAR(b1.object_scale, 0.04, 1e-3);

  GenerateOptions refine_cloud = ball;
  refine_cloud.refinement = GenerateOptions::Refinement::full;
  EXPECT_THROW(session.run(refine_cloud), InputError);  // --refine needs the object's SDF
  GenerateOptions none = box;
  none.n = 0;
  EXPECT_THROW(session.run(none), InputError);
  for (int64_t steps : {int64_t(0), int64_t(1001)}) {  // DDIM steps must be 1 to the checkpoint's T = 1000
    GenerateOptions bad = box;
    bad.sampling.steps = steps;
    EXPECT_THROW(session.run(bad), InputError) << steps;
  }
}

// The committed checkpoint was written before checkpoints recorded the hand representation: it reads as FunCo's own
// (fpa = cfa = on), its bytes as they are, so its hands are the default ones; `generate --no-fpa` on it is refused.
TEST(GenerateStage, TheCommittedCheckpointIsFpaAndCfaOn) {
  const model::LoadedFunco ck = model::load_funco_checkpoint(default_model_checkpoint());
  EXPECT_EQ(ck.raw.config.find("\"representation\""), std::string::npos) << "the committed checkpoint was rewritten";
  EXPECT_EQ(ck.representation, model::Representation{});
  fs::path dir = make_temp_dir("generate_committed_representation");
  GenerateOptions o;
  o.hand = "parametric", o.object = "shape+box", o.n = 1, o.ckpt = default_model_checkpoint(), o.jobs = 1;
  o.representation = model::Representation{.fpa = false, .cfa = true};
  funco::test::expect_input_error([&] { run_generate_stage(dir / "cache", {}, o); },
                                  {"funco_cpu.ckpt: the checkpoint was trained with fpa=on, cfa=on; --no-fpa asks for fpa=off, cfa=on"});
  EXPECT_FALSE(fs::exists(dir / "cache" / "hands")) << "refused before any hand was built";
}

// --clear and --refine move each grasp out of the object: synthesised grasps pushed 15 mm toward the box centre,
// checked against the analytic box (the refinement itself works on the cached grid SDF), on two threads.
TEST(GenerateStage, ClearMovesGraspsOutOfTheObject) {
  LoadedHand h = load_hand({}, "parametric");
  const object::ObjectModel box = synth::demo_object("box");
  auto grasps = synth::GraspSynthesizer(h.model, h.functional, box, synth::SynthOptions{}).generate(4, 7);
  ASSERT_EQ(grasps.size(), 4u);
  eval::GraspSimulator sim(h.model, h.functional, eval::make_demo_shape("box"));
  for (auto& g : grasps) {
    g.T_w.translation() -= 0.015 * g.T_w.translation().normalized();
    EXPECT_GT(sim.penetration(Pose::from(g.T_w), g.q), 0.005) << "pushed in";
  }
  for (auto r : {GenerateOptions::Refinement::clear, GenerateOptions::Refinement::full}) {
    auto cleared = grasps;
    refine_grasps(h, box, r, cleared, 2);
    for (size_t i = 0; i < grasps.size(); ++i) {
      EXPECT_LT(sim.penetration(Pose::from(cleared[i].T_w), cleared[i].q), 0.001) << "grasp " << i;
      EXPECT_EQ(cleared[i].method, grasps[i].method + refinement_suffix(r));
    }
  }
}

// --best-of K: slot i keeps the lowest-energy of candidates i, i + n, …, which are exactly the grasps of one
// n·K run with the same seed; the winner's energy is its score.
TEST(GenerateStage, BestOfKeepsTheLowestEnergyCandidateOfEachSlot) {
  fs::path dir = make_temp_dir("generate_best_of");
  model::FuncoModel net(model::tiny_config());
  nn::VqVae vq(nn::VqVaeConfig{});
  model::save_funco_checkpoint(dir / "tiny.ckpt", net, vq);
  GenerateOptions all;
  all.hand = "parametric", all.object = "shape+box", all.n = 6, all.seed = 3, all.ckpt = dir / "tiny.ckpt", all.jobs = 2;
  all.refinement = GenerateOptions::Refinement::full;
  GenerateOptions best = all;
  best.n = 2, best.best_of = 3;
  GenerateSession session(dir / "cache", {}, dir / "tiny.ckpt", 2);
  const GenerateResult candidates = session.run(all), kept = session.run(best);
  const LoadedHand hand = load_hand({}, "parametric");
  const object::ObjectModel box = synth::demo_object("box");
  const synth::GraspSynthesizer scorer(hand.model, hand.functional, box, synth::SynthOptions{});
  const std::vector<double> energy = grasp_energies(scorer, candidates.grasps, 2);
  ASSERT_EQ(kept.grasps.size(), 2u);
  ASSERT_EQ(kept.ik_rms.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    size_t pick = i;
    for (size_t c = i; c < 6; c += 2)
      if (energy[c] < energy[pick]) pick = c;
    EXPECT_TRUE(kept.grasps[i].T_w.isApprox(candidates.grasps[pick].T_w, 0)) << "slot " << i;
    EXPECT_EQ(kept.grasps[i].q, candidates.grasps[pick].q);
    ASSERT_TRUE(kept.grasps[i].score.has_value());
    EXPECT_DOUBLE_EQ(*kept.grasps[i].score, energy[pick]);
    EXPECT_EQ(kept.grasps[i].method, candidates.grasps[pick].method + "+best3");
  }
  EXPECT_EQ(method_suffix(best), "+refine+best3");
  GenerateOptions unrefined = best;
  unrefined.refinement = GenerateOptions::Refinement::none;
  EXPECT_THROW(session.run(unrefined), InputError);  // nothing to rank by without a refinement
}
