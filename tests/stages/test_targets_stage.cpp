// The targets stage: grasp file -> cached per-grasp part poses.
#include <gtest/gtest.h>

#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/targets.hpp"

using namespace funco;

namespace {

std::vector<grasps::GraspRecord> parametric_grasps(int n) {
  LoadedHand h = load_hand({}, "parametric");
  std::mt19937_64 rng(3);
  std::vector<grasps::GraspRecord> out;
  for (int i = 0; i < n; ++i) {
    grasps::GraspRecord r;
    r.hand = "parametric";
    r.object = i % 2 ? "prim+box" : "prim+sphere";
    r.T_w = Eigen::Isometry3d::Identity();
    r.T_w.translation() = Eigen::Vector3d(0.01 * i, 0, -0.1);
    r.q = sample_reference_config(h.model, rng);
    out.push_back(r);
  }
  return out;
}

}  // namespace

TEST(TargetsStage, MatchesDirectComputationAndCaches) {
  fs::path dir = make_temp_dir("targets_stage");
  auto records = parametric_grasps(6);
  grasps::write_grasps(dir / "g.csv", records);
  auto scale = [](const std::string& o) { return o == "prim+box" ? 0.05 : 0.04; };
  auto sets = run_targets_stage(dir / "cache", {}, dir / "g.csv", scale);
  ASSERT_EQ(sets.size(), 1u);
  const TargetSet& t = sets[0];
  EXPECT_TRUE(t.rebuilt);
  ASSERT_EQ(t.targets.size(), 6u);
  EXPECT_EQ(t.objects, (std::vector<std::string>{"prim+sphere", "prim+box"}));
  EXPECT_EQ(t.object_scales, (std::vector<double>{0.04, 0.05}));
  LoadedHand h = load_hand({}, "parametric");
  FkWorkspace ws(h.model);
  // CSV round trip is exact for poses; compare against FK of the original records.
  GraspTarget direct = grasp_target(h.model, h.functional, Pose::from(records[3].T_w), records[3].q, ws);
  for (int c = 0; c < kSlots * kStateDim; ++c) EXPECT_NEAR(t.targets[3].pose[c], direct.pose[c], 1e-6);
  EXPECT_EQ(t.targets[3].valid, direct.valid);

  auto again = run_targets_stage(dir / "cache", {}, dir / "g.csv", scale);
  EXPECT_FALSE(again[0].rebuilt);
  EXPECT_EQ(again[0].object_of, t.object_of);

  fs::path item;
  for (auto& e : fs::directory_iterator(dir / "cache" / "targets"))
    if (e.path().extension() == ".bin") item = e.path();
  std::string bytes = read_file(item);
  write_file_atomic(item, bytes.substr(0, bytes.size() - 7));
  EXPECT_THROW(load_target_set(item), CorruptCache);
  EXPECT_TRUE(run_targets_stage(dir / "cache", {}, dir / "g.csv", scale)[0].rebuilt);
}

TEST(TargetsStage, WrongJointCountNamesTheRecord) {
  fs::path dir = make_temp_dir("targets_stage_bad");
  auto records = parametric_grasps(3);
  for (auto& r : records) r.q.conservativeResize(5);  // consistent within the file, wrong for the hand
  grasps::write_grasps(dir / "bad.csv", records);
  try {
    run_targets_stage(dir / "cache", {}, dir / "bad.csv", [](const std::string&) { return 0.05; });
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv: record 1: hand 'parametric' has 16 joints, the record gives 5"), std::string::npos)
        << e.what();
  }
}

// The representation round trip (x0 against a random reference → IK) puts every part back where it was.
TEST(TargetsStage, RealisedTargetsPutThePartsBack) {
  fs::path dir = make_temp_dir("targets_realise");
  auto records = parametric_grasps(6);
  grasps::write_grasps(dir / "g.csv", records);
  auto sets = run_targets_stage(dir / "cache", {}, dir / "g.csv", [](const std::string&) { return 0.05; });
  std::vector<double> rms;
  auto back = realise_targets(dir / "cache", {}, sets[0], 3, 7, &rms);
  ASSERT_EQ(back.size(), 3u);
  ASSERT_EQ(rms.size(), 3u);
  LoadedHand h = load_hand({}, "parametric");
  FkWorkspace ws(h.model);
  auto origins = [&](const grasps::GraspRecord& r) {
    forward_kinematics(h.model, Pose::from(r.T_w), r.q, ws);
    std::vector<Pose> world;
    part_poses(h.functional, ws, world);
    return world;
  };
  for (size_t j = 0; j < back.size(); ++j) {
    const auto& orig = records[j * 2];  // evenly strided: 0, 2, 4
    EXPECT_EQ(back[j].object, orig.object);
    EXPECT_EQ(back[j].method, "targets+ik");
    EXPECT_LT(rms[j], 1e-3);
    auto a = origins(back[j]), b = origins(orig);
    ASSERT_EQ(a.size(), b.size());
    for (size_t p = 0; p < a.size(); ++p) EXPECT_LT((a[p].t - b[p].t).norm(), 2e-3) << "grasp " << j << " part " << p;
  }
}
