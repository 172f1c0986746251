// The link-frame view of `annotate --frames`: poses, joint axes, child offsets and clamping against transforms
// composed by hand from the URDF's numbers.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Geometry>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/hand/urdf_loader.hpp"
#include "models/hand/hand_render.hpp"
#include "models/hand/link_frames.hpp"
#include "tests/support/support.hpp"

using namespace funco;
using Eigen::AngleAxisd, Eigen::Vector3d;

namespace {

// palm -> f1 (revolute about x, turned 90 degrees about z, limits [0.2, 1.5]: the open pose clamps it)
//      -> f2 (revolute about y, limits [-1, 1]) -> tip (fixed).
const char* kUrdf = R"(<robot name="frames">
  <link name="palm"/><link name="f1"/><link name="f2"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="f1"/><origin xyz="0 0 0.09" rpy="0 0 1.5707963267948966"/>
    <axis xyz="1 0 0"/><limit lower="0.2" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="f1"/><child link="f2"/><origin xyz="0 0.01 0.05"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="fixed"><parent link="f2"/><child link="tip"/><origin xyz="0 0 0.03"/></joint>
</robot>)";

}  // namespace

TEST(LinkFrames, MatchTransformsComposedByHand) {
  HandModel m = load_hand_urdf_string(kUrdf, ".", "frames", "<frames>");
  const Eigen::VectorXd q = open_pose(m);
  ASSERT_EQ(q.size(), 2);
  EXPECT_DOUBLE_EQ(q[0], 0.2);  // 0 clamped into [0.2, 1.5]
  EXPECT_DOUBLE_EQ(q[1], 0.0);
  const auto f = link_frames(m, q);
  ASSERT_EQ(f.size(), 4u);

  const Eigen::Matrix3d R1 = (AngleAxisd(M_PI / 2, Vector3d::UnitZ()) * AngleAxisd(0.2, Vector3d::UnitX())).toRotationMatrix();
  EXPECT_TRUE(f[1].pose.R.isApprox(R1, 1e-12));
  EXPECT_TRUE(f[1].pose.t.isApprox(Vector3d(0, 0, 0.09), 1e-12));
  EXPECT_TRUE(f[2].pose.t.isApprox(Vector3d(0, 0, 0.09) + R1 * Vector3d(0, 0.01, 0.05), 1e-12));
  EXPECT_TRUE(f[3].pose.t.isApprox(f[2].pose.t + R1 * Vector3d(0, 0, 0.03), 1e-12));

  EXPECT_EQ(f[1].link, "f1");
  EXPECT_EQ(f[1].parent, "palm");
  EXPECT_EQ(f[1].joint, "j1");
  EXPECT_EQ(f[1].joint_type, "revolute");
  EXPECT_TRUE(f[1].joint_axis.isApprox(Vector3d::UnitX()));
  EXPECT_TRUE(f[1].clamped);
  EXPECT_FALSE(f[2].clamped);
  EXPECT_EQ(f[3].joint_type, "fixed");
  EXPECT_EQ(f[3].dof, -1);
  EXPECT_TRUE(f[3].joint_axis.isZero());
  EXPECT_EQ(f[0].joint_type, "");

  // The offset to the child is the child's joint origin, whatever the child's own joint value.
  EXPECT_TRUE(f[0].child_offset.isApprox(Vector3d(0, 0, 0.09), 1e-12));
  EXPECT_TRUE(f[1].child_offset.isApprox(Vector3d(0, 0.01, 0.05), 1e-12));
  EXPECT_TRUE(f[2].has_child);
  EXPECT_FALSE(f[3].has_child);
  EXPECT_FALSE(f[0].has_geometry);
}

TEST(LinkFrames, NearestAxis) {
  double c = 0;
  EXPECT_EQ(nearest_axis(Vector3d(0.1, -0.9, 0.2), &c), "-y");
  EXPECT_NEAR(c, 0.9 / std::sqrt(0.86), 1e-12);
  EXPECT_EQ(nearest_axis(Vector3d(0, 0, 2)), "+z");
  EXPECT_EQ(nearest_axis(Vector3d::Zero(), &c), "");
  EXPECT_EQ(c, 0);
}

TEST(LinkFrames, RenderHasThreeViews) {
  HandModel m = load_hand_urdf_string(kUrdf, ".", "frames", "<frames>");
  cv::Mat img = render_link_frames(m, open_pose(m), 200);
  EXPECT_EQ(img.cols, 600);
  EXPECT_EQ(img.rows, 200);
  // The axes are drawn: some pure-ish red pixels (BGR) exist.
  int red = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto p = img.at<cv::Vec3b>(y, x);
      red += p[2] > 200 && p[1] < 60 && p[0] < 60;
    }
  EXPECT_GT(red, 10);
}

// Every shipped URDF: frames are rotations, each child offset is that child's joint origin, limits hold.
TEST(LinkFrames, EveryShippedUrdf) {
  FUNCO_REQUIRE_DATA();
  for (const auto& name : registered_hands()) {
    HandModel m = load_hand_urdf(hand_urdf_path(test::data_dir(), name), name);
    const Eigen::VectorXd q = open_pose(m);
    const auto f = link_frames(m, q);
    ASSERT_EQ(f.size(), m.links.size()) << name;
    std::vector<bool> seen(m.links.size());
    for (size_t k = 0; k < f.size(); ++k) {
      EXPECT_TRUE((f[k].pose.R * f[k].pose.R.transpose()).isIdentity(1e-9)) << name << " " << f[k].link;
      if (f[k].dof >= 0) {
        EXPECT_TRUE(f[k].q >= f[k].lower && f[k].q <= f[k].upper) << name << " " << f[k].link;
      }
      const int p = m.links[k].parent;
      if (p >= 0 && !seen[size_t(p)]) {
        seen[size_t(p)] = true;
        EXPECT_LT((f[size_t(p)].child_offset - m.links[k].origin.t).norm(), 1e-9)
            << name << " " << f[k].link;
      }
    }
  }
}
