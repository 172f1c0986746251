// The grasps stage: synthesise + filter per hand x object, resumable round by round; the set statistics.
#include <gtest/gtest.h>

#include <set>

#include "datasets/grasps/grasp_set.hpp"
#include "eval/perturb.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/grasps.hpp"
#include "tests/support/support.hpp"

using namespace funco;
namespace fs = std::filesystem;

namespace {

GraspsStageOptions box_options(int target) {
  GraspsStageOptions o;
  o.hands = {"parametric"};
  o.objects = {"shape+box"};
  o.target = target;
  o.round = 4;
  o.max_candidates = 12;
  o.seed = 5;
  return o;
}

}  // namespace

TEST(GraspsStage, ResumesRoundByRoundAndRaisingTheTargetOnlyRunsTheMissingRounds) {
  fs::path cache = make_temp_dir("grasps_stage");
  auto first = run_grasps_stage(cache, {}, box_options(1));
  ASSERT_EQ(first.pairs.size(), 1u);
  const PairProgress& a = first.pairs[0];
  EXPECT_TRUE(a.ran);
  EXPECT_GE(a.rounds, 1);
  EXPECT_EQ(a.candidates, 4 * a.rounds);
  EXPECT_EQ(size_t(a.survivors), first.survivors.size());
  for (const auto& r : first.survivors) {
    EXPECT_EQ(r.hand, "parametric");
    EXPECT_EQ(r.object, "shape+box");
  }

  // The same target again: everything from the cache.
  auto again = run_grasps_stage(cache, {}, box_options(1));
  EXPECT_FALSE(again.pairs[0].ran);
  EXPECT_EQ(again.pairs[0].rounds, a.rounds);
  ASSERT_EQ(again.survivors.size(), first.survivors.size());

  // A larger target continues from the committed rounds up to max_candidates; the earlier survivors are kept
  // unchanged and the result equals a run made in one go.
  auto more = run_grasps_stage(cache, {}, box_options(100));
  EXPECT_TRUE(more.pairs[0].ran);
  EXPECT_EQ(more.pairs[0].candidates, 12);
  ASSERT_GE(more.survivors.size(), first.survivors.size());
  for (size_t i = 0; i < first.survivors.size(); ++i) EXPECT_EQ(more.survivors[i].seed, first.survivors[i].seed);
  fs::path fresh = make_temp_dir("grasps_stage_once");
  auto once = run_grasps_stage(fresh, {}, box_options(100));
  ASSERT_EQ(once.survivors.size(), more.survivors.size());
  for (size_t i = 0; i < once.survivors.size(); ++i) {
    EXPECT_EQ(once.survivors[i].seed, more.survivors[i].seed);
    EXPECT_TRUE(once.survivors[i].q.isApprox(more.survivors[i].q, 1e-12));
  }
}

// A fresh cache continues from a set the stage wrote (a fresh clone and the committed set): the pair starts from
// the set's survivors and counters and ends as a run made in one go; a changed key is not resumed.
TEST(GraspsStage, FreshCacheResumesFromAWrittenSet) {
  auto first = run_grasps_stage(make_temp_dir("grasps_resume_a"), {}, box_options(1));
  fs::path set = make_temp_dir("grasps_resume_set") / "set.fgs";
  write_stage_grasp_set(set, first, box_options(1));
  auto o = box_options(100);
  o.resume_from = set;
  auto resumed = run_grasps_stage(make_temp_dir("grasps_resume_b"), {}, o);
  EXPECT_TRUE(resumed.pairs[0].resumed);
  EXPECT_EQ(resumed.pairs[0].candidates, 12);
  auto once = run_grasps_stage(make_temp_dir("grasps_resume_c"), {}, box_options(100));
  ASSERT_EQ(resumed.survivors.size(), once.survivors.size());
  for (size_t i = 0; i < once.survivors.size(); ++i) EXPECT_EQ(resumed.survivors[i].seed, once.survivors[i].seed);
  EXPECT_EQ(resumed.pairs[0].synth_cpu > 0, true);
  auto other = box_options(1);
  other.seed = 6;  // another key
  other.resume_from = set;
  EXPECT_FALSE(run_grasps_stage(make_temp_dir("grasps_resume_d"), {}, other).pairs[0].resumed);
}

// After a simulator or synthesiser change a set is re-filtered (`grasps --filter`) and topped up: the filtered set's
// pairs carry their counters over, the new rounds are numbered after the old ones (no candidate repeats), and the
// old key is recorded. The unfiltered old set is not resumed under the new key.
TEST(GraspsStage, ARefilteredSetIsCarriedOverAndToppedUp) {
  auto old_options = box_options(1);
  old_options.synth.max_palm_distance = 0.04;  // "the synthesiser of an earlier version"
  fs::path dir = make_temp_dir("grasps_carry");
  auto first = run_grasps_stage(dir / "cache_a", {}, old_options);
  ASSERT_FALSE(first.survivors.empty());
  write_stage_grasp_set(dir / "old.fgs", first, old_options);
  auto filtered = filter_grasp_file(dir / "cache_a", {}, dir / "old.fgs", {}, {}, {}, dir / "refiltered.fgs", 0);
  const auto carried = grasps::read_grasp_set(dir / "refiltered.fgs");
  ASSERT_EQ(carried.manifest.extra.at("stage_pairs").size(), 1u);
  EXPECT_EQ(carried.manifest.extra["stage_pairs"][0]["survivors"], filtered["survivors"]);

  auto o = box_options(100);
  o.resume_from = dir / "old.fgs";
  EXPECT_FALSE(run_grasps_stage(dir / "cache_b", {}, o).pairs[0].resumed);

  o.resume_from = dir / "refiltered.fgs";
  auto topped = run_grasps_stage(dir / "cache_c", {}, o);
  const PairProgress& p = topped.pairs[0];
  EXPECT_TRUE(p.resumed);
  EXPECT_EQ(p.carried_from, first.pairs[0].key);
  EXPECT_NE(p.key, first.pairs[0].key);
  EXPECT_EQ(p.candidates, 12);
  EXPECT_EQ(p.rounds, 3);
  ASSERT_GE(topped.survivors.size(), carried.records.size());
  std::set<int64_t> seeds;
  for (size_t i = 0; i < topped.survivors.size(); ++i) {
    if (i < carried.records.size()) {
      EXPECT_EQ(topped.survivors[i].seed, carried.records[i].seed);
    }
    ASSERT_TRUE(topped.survivors[i].seed.has_value());
    EXPECT_TRUE(seeds.insert(*topped.survivors[i].seed).second) << "a candidate synthesised twice";
  }
  // The topped-up set records the provenance and resumes under the new key as any stage set.
  write_stage_grasp_set(dir / "new.fgs", topped, o);
  EXPECT_EQ(grasps::read_grasp_set(dir / "new.fgs").manifest.extra["pairs"][0]["carried_from"], first.pairs[0].key);
  o.resume_from = dir / "new.fgs";
  auto again = run_grasps_stage(dir / "cache_d", {}, o);
  EXPECT_TRUE(again.pairs[0].resumed);
  EXPECT_FALSE(again.pairs[0].ran);
  EXPECT_EQ(again.pairs[0].carried_from, first.pairs[0].key);
  fs::remove_all(dir);
}

TEST(GraspsStage, DamagedPairCacheIsRebuilt) {
  fs::path cache = make_temp_dir("grasps_stage_damage");
  auto first = run_grasps_stage(cache, {}, box_options(1));
  fs::path fgs = cache / "grasps" / "parametric.shape+box.fgs";
  ASSERT_TRUE(fs::exists(fgs));
  std::string bytes = read_file(fgs);
  write_file_atomic(fgs, bytes.substr(0, bytes.size() / 2));
  auto again = run_grasps_stage(cache, {}, box_options(1));
  EXPECT_TRUE(again.pairs[0].ran);
  EXPECT_EQ(again.pairs[0].rounds, first.pairs[0].rounds);
  EXPECT_EQ(again.survivors.size(), first.survivors.size());
}

TEST(GraspsStage, StatsCountPerHandSplitAndObject) {
  std::vector<grasps::GraspRecord> rs;
  for (int i = 0; i < 5; ++i) {
    grasps::GraspRecord r;
    r.hand = i < 3 ? "parametric" : "other";
    r.object = i % 2 ? "shape+box" : "shape+sphere";
    r.T_w = Eigen::Isometry3d::Identity();
    r.T_w.translation() = Eigen::Vector3d(0.01 * i, 0, 0);
    r.q = Eigen::VectorXd::Constant(2, 0.1 * i);
    rs.push_back(r);
  }
  auto s = grasp_set_stats({}, rs);
  EXPECT_EQ(s["total"], 5);
  EXPECT_EQ(s["hands"]["parametric"]["grasps"], 3);
  EXPECT_EQ(s["hands"]["parametric"]["per_object"]["shape+sphere"], 2);
  EXPECT_EQ(s["hands"]["parametric"]["min_per_object"], 1);
  EXPECT_EQ(s["hands"]["parametric"]["per_split"]["shape"], 3);
  // Diversity of parametric (i = 0, 1, 2): x steps 0.01 m (sample std 0.01), two joints step 0.1 (std 0.1); 8 dims.
  EXPECT_NEAR(s["hands"]["parametric"]["diversity"].get<double>(), (0.01 + 2 * 0.1) / 8.0, 1e-9);
  EXPECT_TRUE(s["hands"]["other"]["diversity"].get<double>() > 0);
}

TEST(GraspsStage, BadOptionsAreInputErrors) {
  auto o = box_options(1);
  o.round = 0;
  test::expect_input_error([&] { run_grasps_stage(make_temp_dir("grasps_bad"), {}, o); }, {"--round"});
}

// The robust filter keeps the plain survivors that also hold in every trial of eval::perturb_wrists (directions by
// input index); a margin that moves the hand off the object keeps nothing; bad margins are input errors.
TEST(GraspsStage, RobustFilterKeepsSurvivorsThatHoldWithTheWristMoved) {
  fs::path cache = make_temp_dir("grasps_robust");
  auto candidates = synthesize_candidates(cache, {}, box_options(1), 12);
  ASSERT_EQ(candidates.size(), 12u);
  auto plain = filter_grasps(cache, {}, candidates, "candidates", 0);
  ASSERT_GE(plain.size(), 1u) << "the parametric hand should hold the box at least once in 12";

  const RobustMargin margin{0.001, 2};  // measured: 3 plain survivors, 1 robust
  auto robust = filter_grasps(cache, {}, candidates, "candidates", 0, nullptr, margin);
  std::vector<char> holds(candidates.size());
  std::vector<eval::SimResult> as_is;
  filter_grasps(cache, {}, candidates, "candidates", 0, &as_is);
  for (size_t i = 0; i < candidates.size(); ++i) holds[i] = as_is[i].success;
  for (int t = 1; t <= margin.trials; ++t) {
    std::vector<eval::SimResult> moved;
    filter_grasps(cache, {}, eval::perturb_wrists(candidates, margin.wrist_m, t), "moved", 0, &moved);
    for (size_t i = 0; i < candidates.size(); ++i) holds[i] = holds[i] && moved[i].success;
  }
  std::vector<int64_t> expected, got;
  for (size_t i = 0; i < candidates.size(); ++i)
    if (holds[i]) expected.push_back(candidates[i].seed.value());
  for (const auto& r : robust) got.push_back(r.seed.value());
  EXPECT_EQ(got, expected);
  EXPECT_LE(robust.size(), plain.size());

  EXPECT_TRUE(filter_grasps(cache, {}, candidates, "candidates", 0, nullptr, {0.3, 1}).empty());
  test::expect_input_error([&] { filter_grasps(cache, {}, candidates, "candidates", 0, nullptr, {-0.001, 1}); },
                           {"candidates", "robust"});
  test::expect_input_error([&] { filter_grasps(cache, {}, candidates, "candidates", 0, nullptr, {0.001, 0}); },
                           {"candidates", "trials"});
  fs::remove_all(cache);
}

// A file filter runs pair by pair and resumes from the partial file of an interrupted run with the same key: its
// finished pairs are taken as they are (tagged here to tell), the rest simulated; a partial with another key or a
// damaged one is ignored, and the partial is gone once the output is written.
TEST(GraspsStage, FileFilterResumesFromAPartialFileWithTheSameKey) {
  fs::path dir = make_temp_dir("grasps_filter_file");
  auto opt = box_options(1);
  opt.objects = {"shape+box", "shape+sphere"};
  auto candidates = synthesize_candidates(dir, {}, opt, 6);
  grasps::write_grasp_set(dir / "in.fgs", candidates, {});
  const RobustMargin margin;  // the plain filter: resumption does not depend on the margin
  const fs::path out = dir / "kept.fgs", partial = dir / "kept.partial.fgs";

  auto whole = filter_grasp_file(dir, {}, dir / "in.fgs", {}, {}, margin, out, 0);
  EXPECT_EQ(whole["grasps"], 12);
  EXPECT_EQ(whole["pairs"], 2);
  EXPECT_EQ(whole["resumed_pairs"], 0);
  EXPECT_FALSE(fs::exists(partial));
  auto expected = grasps::read_grasp_set(out).records;
  ASSERT_EQ(whole["survivors"], expected.size());

  // An interrupted run: the box pair finished (its survivors tagged), the sphere pair not.
  nlohmann::json key = whole;
  for (auto f : {"input", "grasps", "survivors", "pairs", "resumed_pairs", "out"}) key.erase(f);
  std::vector<grasps::GraspRecord> box;
  for (auto r : expected)
    if (r.object == "shape+box") r.method = "from-partial", box.push_back(r);
  ASSERT_FALSE(box.empty()) << "the parametric hand should hold the box at least once in 6";
  grasps::GraspSetManifest m;
  m.extra = {{"key", key}, {"done", {"parametric/shape+box"}}};
  grasps::write_grasp_set(partial, box, m);
  auto resumed = filter_grasp_file(dir, {}, dir / "in.fgs", {}, {}, margin, out, 0);
  EXPECT_EQ(resumed["resumed_pairs"], 1);
  auto got = grasps::read_grasp_set(out).records;
  ASSERT_EQ(got.size(), expected.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].seed, expected[i].seed);
    EXPECT_EQ(got[i].method, got[i].object == "shape+box" ? "from-partial" : expected[i].method);
  }
  EXPECT_FALSE(fs::exists(partial));

  // Another margin is another key; a truncated partial is damaged: both start from scratch.
  grasps::write_grasp_set(partial, box, m);
  EXPECT_EQ(filter_grasp_file(dir, {}, dir / "in.fgs", {}, {}, {0.001, 1}, out, 0)["resumed_pairs"], 0);
  grasps::write_grasp_set(partial, box, m);
  fs::resize_file(partial, fs::file_size(partial) / 2);
  EXPECT_EQ(filter_grasp_file(dir, {}, dir / "in.fgs", {}, {}, margin, out, 0)["resumed_pairs"], 0);
  fs::remove_all(dir);
}
