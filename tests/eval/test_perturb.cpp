// Wrist perturbation probes: exact distance, nothing else changed, reproducible, isotropic.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "eval/perturb.hpp"

namespace funco::eval {
namespace {

std::vector<grasps::GraspRecord> records(int n) {
  std::vector<grasps::GraspRecord> rs(n);
  for (int i = 0; i < n; ++i) {
    rs[i].T_w = Eigen::Translation3d(0.01 * i, -0.02, 0.05) * Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitY());
    rs[i].q = Eigen::VectorXd::Constant(3, 0.1 * i);
  }
  return rs;
}

TEST(Perturb, MovesEachWristExactlyTheDistanceAndNothingElse) {
  auto in = records(50);
  auto out = perturb_wrists(in, 0.002);
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_NEAR((out[i].T_w.translation() - in[i].T_w.translation()).norm(), 0.002, 1e-15);
    EXPECT_TRUE(out[i].T_w.linear() == in[i].T_w.linear());
    EXPECT_TRUE(out[i].q == in[i].q);
  }
  auto zero = perturb_wrists(in, 0);
  for (size_t i = 0; i < in.size(); ++i) EXPECT_TRUE(zero[i].T_w.matrix() == in[i].T_w.matrix());
}

TEST(Perturb, SameSeedSameProbesOtherSeedOthers) {
  auto in = records(20);
  auto a = perturb_wrists(in, 0.01, 7), b = perturb_wrists(in, 0.01, 7), c = perturb_wrists(in, 0.01, 8);
  int differ = 0;
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_TRUE(a[i].T_w.matrix() == b[i].T_w.matrix());
    differ += (a[i].T_w.translation() - c[i].T_w.translation()).norm() > 1e-6;
  }
  EXPECT_EQ(differ, 20);
}

// Uniform on the sphere: mean direction 0, second moment I/3 (sampling error ~1/sqrt(n)).
TEST(Perturb, DirectionsAreIsotropic) {
  const int n = 20000;
  auto in = records(1);
  in.resize(n, in[0]);
  auto out = perturb_wrists(in, 1.0);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d d = out[i].T_w.translation() - in[i].T_w.translation();
    mean += d / n;
    second += d * d.transpose() / n;
  }
  EXPECT_LT(mean.norm(), 0.03);
  EXPECT_LT((second - Eigen::Matrix3d::Identity() / 3).cwiseAbs().maxCoeff(), 0.02);
}

}  // namespace
}  // namespace funco::eval
