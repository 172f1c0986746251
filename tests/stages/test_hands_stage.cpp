// The hands stage: cached per hand with a manifest; a rerun is a no-op; a damaged cache file is rebuilt.
#include <gtest/gtest.h>

#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "stages/hands.hpp"
#include "tests/support/support.hpp"

using namespace funco;

TEST(HandsStage, SecondRunIsNoOpAndCorruptCacheIsRebuilt) {
  fs::path cache = make_temp_dir("hands_stage");
  auto first = run_hands_stage(cache, {}, {"parametric"}, {}, 1);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_TRUE(first[0].rebuilt);
  EXPECT_EQ(first[0].tensors.valid_count(), 20);
  auto second = run_hands_stage(cache, {}, {"parametric"}, {}, 1);
  EXPECT_FALSE(second[0].rebuilt);
  EXPECT_EQ(second[0].tensors.clouds, first[0].tensors.clouds);
  EXPECT_EQ(second[0].tensors.ref_poses, first[0].tensors.ref_poses);

  fs::path file = cache / "hands" / "parametric.bin";
  std::string bytes = read_file(file);
  write_file_atomic(file, bytes.substr(0, bytes.size() / 2));  // truncated
  EXPECT_THROW(load_hand_tensors(file), CorruptCache);
  auto third = run_hands_stage(cache, {}, {"parametric"}, {}, 1);
  EXPECT_TRUE(third[0].rebuilt);
  EXPECT_EQ(third[0].tensors.clouds, first[0].tensors.clouds);
  EXPECT_NO_THROW(load_hand_tensors(file));

  // Ablations are separate cache items.
  FunctionalOptions nofpa;
  nofpa.fpa = false;
  auto ablated = run_hands_stage(cache, {}, {"parametric"}, nofpa, 1);
  EXPECT_TRUE(ablated[0].rebuilt);
  EXPECT_TRUE(fs::exists(cache / "hands" / "parametric.nofpa.bin"));
}

// A caller that holds the hand gets the stage's tensors: built from its hand on a miss (and cached), read on a hit.
TEST(HandsStage, StageHandTensorsOfALoadedHandAreTheStages) {
  fs::path cache = make_temp_dir("hands_stage_loaded");
  LoadedHand h = load_hand({}, "parametric");
  const HandTensors built = stage_hand_tensors(cache, {}, "parametric", h);
  EXPECT_TRUE(fs::exists(cache / "hands" / "parametric.bin"));
  auto stage = run_hands_stage(cache, {}, {"parametric"}, {}, 1);
  EXPECT_FALSE(stage[0].rebuilt);  // the miss above committed the item
  EXPECT_EQ(stage[0].tensors.clouds, built.clouds);
  EXPECT_EQ(stage[0].tensors.ref_poses, built.ref_poses);
  EXPECT_EQ(stage_hand_tensors(cache, {}, "parametric", h).clouds, built.clouds);
}

TEST(HandsStage, TensorsConsistentWithTheFunctionalHand) {
  fs::path cache = make_temp_dir("hands_stage2");
  const HandTensors t = run_hands_stage(cache, {}, {"parametric"}, {}, 1)[0].tensors;
  EXPECT_EQ(t.dof, 16);
  EXPECT_EQ(t.edges.size() / 2, size_t(t.valid_count() - 1));
  EXPECT_EQ(t.references, 16);
  for (int s = 0; s < kSlots; ++s) {
    if (!t.valid[s]) {
      EXPECT_EQ(t.node_attr.row(s).norm(), 0) << s;
      continue;
    }
    double w = 0;
    for (int j = 0; j < t.cloud_points; ++j) w += t.region[s * t.cloud_points + j];
    EXPECT_NEAR(w, 1.0, 1e-4);
  }
  // The wrist's reference pose relative to itself is the identity.
  for (int k = 0; k < t.references; ++k)
    for (int c = 0; c < 6; ++c) EXPECT_NEAR(t.ref_poses[k * kSlots * 6 + c], 0.f, 1e-6);
  // Reference configurations lie between the limits, on the D(R,O) family's "mostly open" side.
  for (int k = 0; k < t.references; ++k)
    for (int d = 0; d < t.dof; ++d) {
      float q = t.q_ref[k * t.dof + d], lo = t.lower[d], hi = t.upper[d];
      EXPECT_GE(q, lo + 0.149f * (hi - lo) - 1e-6f);
      EXPECT_LE(q, lo + 0.351f * (hi - lo) + 1e-6f);
    }
}

TEST(HandsStage, AllRealHands) {
  FUNCO_REQUIRE_DATA();
  fs::path cache = make_temp_dir("hands_stage_real");
  auto results = run_hands_stage(cache, test::data_dir(), registered_hands(), {}, 2);
  ASSERT_EQ(results.size(), 9u);
  for (auto& r : results) {
    EXPECT_GE(r.tensors.valid_count(), 7) << r.hand;
    EXPECT_LT(r.tensors.max_ortho_error, 1e-9) << r.hand;
  }
  auto again = run_hands_stage(cache, test::data_dir(), {"allegro", "barrett"}, {}, 2);
  EXPECT_FALSE(again[0].rebuilt);
  EXPECT_FALSE(again[1].rebuilt);
}

namespace {
std::string ascii_stl_box(double sx, double sy, double sz) {
  // 12 triangles of an axis-aligned box centred at the origin (normals left to the loader).
  double x[2] = {-sx / 2, sx / 2}, y[2] = {-sy / 2, sy / 2}, z[2] = {-sz / 2, sz / 2};
  auto v = [&](int i) { return std::to_string(x[i & 1]) + " " + std::to_string(y[(i >> 1) & 1]) + " " + std::to_string(z[i >> 2]); };
  const int tris[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                           {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  std::string s = "solid box\n";
  for (auto& t : tris) {
    s += "facet normal 0 0 0\nouter loop\n";
    for (int k : t) s += "vertex " + v(k) + "\n";
    s += "endloop\nendfacet\n";
  }
  return s + "endsolid box\n";
}
}  // namespace

TEST(HandsStage, ChangedMeshRebuildsOnlyThatHand) {
  fs::path root = make_temp_dir("hands_stage_mesh");
  fs::path data = root / "data", ann = root / "annotations", cache = root / "cache";
  write_file_atomic(data / "hand/meshes/palm.stl", ascii_stl_box(0.08, 0.02, 0.09));
  write_file_atomic(data / "hand/meshes/finger.stl", ascii_stl_box(0.015, 0.015, 0.05));
  write_file_atomic(data / "hand/hand.urdf", R"(<robot name="two">
  <link name="palm"><visual><origin xyz="0 0 0.045"/><geometry><mesh filename="meshes/palm.stl"/></geometry></visual></link>
  <link name="f1"><visual><origin xyz="0 0 0.025"/><geometry><mesh filename="meshes/finger.stl"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="f1"/><origin xyz="0 0 0.09"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="1.5" effort="1" velocity="1"/></joint></robot>)");
  write_file_atomic(ann / "two.yaml", "hand: two\nurdf: hand/hand.urdf\nwrist: {links: [palm], forward: [0, 0, 1], closing: [0, 1, 0]}\n"
                                      "digits:\n  index: {forward: [0, 0, 1], closing: [0, 1, 0], parts: {proximal: [f1]}}\n");
  setenv("FUNCO_ANNOTATIONS", ann.c_str(), 1);
  auto a = run_hands_stage(cache, data, {"two"}, {}, 1);
  auto b = run_hands_stage(cache, data, {"two"}, {}, 1);
  write_file_atomic(data / "hand/meshes/finger.stl", ascii_stl_box(0.015, 0.015, 0.06));
  auto c = run_hands_stage(cache, data, {"two"}, {}, 1);
  unsetenv("FUNCO_ANNOTATIONS");
  EXPECT_TRUE(a[0].rebuilt);
  EXPECT_FALSE(b[0].rebuilt);
  EXPECT_TRUE(c[0].rebuilt);
  EXPECT_EQ(c[0].tensors.valid_count(), 2);
  EXPECT_NE(c[0].tensors.clouds, a[0].tensors.clouds);
}
