// Grasp files in D(R,O)'s layout are converted through the hand's URDF: its root mount (ShadowHand's palm is
// turned 90° about z from D(R,O)'s last virtual link) and mimic joints; the plain pose writers refuse a record
// that is still in D(R,O)'s layout instead of writing it as a root pose.
#include <gtest/gtest.h>

#include "datasets/grasps/cmap.hpp"
#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/grasp_files.hpp"
#include "tests/support/support.hpp"

using namespace funco;
namespace fs = std::filesystem;

namespace {

// A hand-layout record of `hand` at a fixed pose and mid-range joints.
grasps::GraspRecord record_of(const LoadedHand& h, const std::string& name) {
  grasps::GraspRecord r;
  r.hand = name, r.object = "shape+box", r.method = "test";
  r.T_w = Eigen::Translation3d(0.01, -0.02, 0.15) * Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
  r.q = h.model.mid();
  return r;
}

void expect_round_trip(const fs::path& data, const std::string& name, bool mount_turns_root) {
  const LoadedHand h = load_hand(data, name);
  const grasps::GraspRecord r = record_of(h, name);
  fs::path dir = make_temp_dir("grasp_files");
  write_hand_grasps(dir / "g.pt", {r}, data);

  const auto raw = grasps::read_cmap_dataset(dir / "g.pt").records;  // D(R,O)'s values as its code reads them
  ASSERT_EQ(raw.size(), 1u);
  EXPECT_TRUE(raw[0].dro_layout);
  EXPECT_EQ(int(raw[0].q.size()) + 6, h.model.dro_dim());
  const double turn = Eigen::AngleAxisd(raw[0].T_w.linear().transpose() * r.T_w.linear()).angle();
  if (mount_turns_root) EXPECT_NEAR(turn, M_PI / 2, 1e-4);
  else EXPECT_LT(turn, 1e-6);

  const auto back = read_hand_grasps(dir / "g.pt", data);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_FALSE(back[0].dro_layout);
  EXPECT_LT((back[0].T_w.matrix() - r.T_w.matrix()).cwiseAbs().maxCoeff(), 1e-6);  // float32 in the file
  ASSERT_EQ(back[0].q.size(), r.q.size());
  EXPECT_LT((back[0].q - r.q).cwiseAbs().maxCoeff(), 1e-6);
}

}  // namespace

TEST(GraspFiles, PtRoundTripThroughTheHandsUrdf) { expect_round_trip({}, "parametric", false); }

TEST(GraspFiles, ShadowHandMountIsAppliedBothWays) {
  FUNCO_REQUIRE_DATA();
  expect_round_trip(test::data_dir(), "shadowhand", true);
}

TEST(GraspFiles, PoseWritersRefuseARecordInDroLayout) {
  fs::path dir = make_temp_dir("grasp_files_bad");
  grasps::GraspRecord r = record_of(load_hand({}, "parametric"), "parametric");
  grasps::set_from_dro_q(r, grasps::to_dro_q(r));
  test::expect_input_error([&] { grasps::write_grasps(dir / "g.csv", {r}); }, {"g.csv", "D(R,O)'s layout"});
  test::expect_input_error([&] { grasps::write_grasps(dir / "g.fgs", {r}); }, {"g.fgs", "D(R,O)'s layout"});
  EXPECT_FALSE(fs::exists(dir / "g.csv"));
  grasps::write_csv(dir / "d.csv", {r}, grasps::Layout::Dro);  // D(R,O)'s own layout takes it as it is
  EXPECT_TRUE(read_hand_grasps(dir / "d.csv", {}).at(0).T_w.isApprox(r.T_w, 1e-12));
}
