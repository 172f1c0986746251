// The grasp picture marks the hand's triangles inside the object red (given the object's SDF), and only those.
#include <gtest/gtest.h>

#include "datasets/hand/hand_registry.hpp"
#include "models/hand/grasp_render.hpp"

using namespace funco;
using Eigen::Vector3d;

namespace {

int red_pixels(const cv::Mat& img) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);  // BGR
      n += p[2] > 120 && p[2] > 2 * p[1] && p[2] > 2 * p[0];
    }
  return n;
}

}  // namespace

TEST(GraspRender, PenetratingTrianglesAreRed) {
  LoadedHand h = load_hand({}, "parametric");
  // A thin wide slab through the hand: triangles with a corner in it stick out of it, so they are seen.
  const Vector3d half(0.2, 0.2, 0.004);
  const TriMesh box = make_box(2 * half);
  auto sdf = [&](const Vector3d& p) {
    const Vector3d q = p.cwiseAbs() - half;
    return q.cwiseMax(0).norm() + std::min(q.maxCoeff(), 0.0);
  };
  const Eigen::VectorXd q = h.model.mid();
  Pose sunk;  // the wrist in the slab's middle plane
  Pose away;
  away.t = Vector3d(0.5, 0, 0);
  EXPECT_GT(red_pixels(render_grasp(h.model, sunk, q, box.vertices, box.triangles, "sunk", 200, sdf)), 100);
  EXPECT_EQ(red_pixels(render_grasp(h.model, away, q, box.vertices, box.triangles, "away", 200, sdf)), 0);
  EXPECT_EQ(red_pixels(render_grasp(h.model, sunk, q, box.vertices, box.triangles, "no sdf", 200)), 0);
}
