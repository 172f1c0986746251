// Synthesised candidates against the simulator's filter mode (docs/design.md §8/§9): the parametric hand on a box
// (no data needed) and allegro on a YCB object (data folder; docs/synthesis.md has the measured rates).
#include <filesystem>

#include <gtest/gtest.h>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/object/object_cache.hpp"
#include "datasets/synth/demo_object.hpp"
#include "datasets/synth/synthesizer.hpp"
#include "eval/simulator.hpp"
#include "pipeline/core/paths.hpp"
#include "tests/support/support.hpp"

namespace funco::synth {
namespace {

// Measured rates (docs/synthesis.md), with margin for the small samples here.
constexpr int kParametricBoxSurvivors = 1;  // of 8 (measured 2-4 of 16: the box is not its strength)
constexpr int kAllegroLemonSurvivors = 2;   // of 10 (measured 33-67 % at n = 12)

// Filter survivors among n candidates.
int survivors(const LoadedHand& h, std::shared_ptr<const object::ObjectModel> obj, int n, uint64_t seed, int* candidates) {
  SynthOptions opt;
  GraspSynthesizer syn(h.model, h.functional, *obj, opt);
  auto recs = syn.generate(n, seed);
  *candidates = int(recs.size());
  eval::SimOptions so;
  so.filter_mode = true;
  eval::GraspSimulator sim(h.model, h.functional, std::make_shared<eval::GridShape>(obj), so);
  std::vector<eval::GraspInput> in;
  for (auto& r : recs) in.push_back({Pose::from(r.T_w), r.q});
  int ok = 0;
  for (auto& r : eval::evaluate_grasps(sim, in, 0, "")) ok += r.success;
  return ok;
}

TEST(SynthFilter, ParametricHandOnABoxPassesTheFilter) {
  auto h = load_hand({}, "parametric");
  auto box = std::make_shared<const object::ObjectModel>(demo_object("box"));
  int n = 0;
  int ok = survivors(h, box, 8, 5, &n);
  EXPECT_EQ(n, 8);
  EXPECT_GE(ok, kParametricBoxSurvivors) << ok << " of " << n << " survived";
}

TEST(SynthFilter, AllegroOnAYcbObjectPassesTheFilter) {
  FUNCO_REQUIRE_DATA();
  auto h = load_hand(test::data_dir(), "allegro");
  auto cache = make_temp_dir("synth_filter");
  object::ObjectBuildOptions bo;
  bo.sdf.resolution = 64;
  bo.samples = 8000;
  auto obj = std::make_shared<const object::ObjectModel>(object::load_object(cache, test::data_dir(), "ycb+lemon", bo));
  int n = 0;
  int ok = survivors(h, obj, 10, 1, &n);
  EXPECT_EQ(n, 10);
  EXPECT_GE(ok, kAllegroLemonSurvivors) << ok << " of " << n << " survived";
  std::filesystem::remove_all(cache);
}

}  // namespace
}  // namespace funco::synth
