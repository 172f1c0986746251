// Depth -> point cloud on an image rendered from a known mesh and pose: the cloud must lie on the mesh.
#include <gtest/gtest.h>

#include <random>

#include "models/object/camera.hpp"
#include "models/object/exact.hpp"
#include "models/mesh/mesh.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"

using namespace funco;
using namespace funco::object;

static CameraIntrinsics test_camera() {
  CameraIntrinsics K;
  K.fx = K.fy = 525, K.cx = 159.5, K.cy = 119.5, K.width = 320, K.height = 240;
  return K;
}

static Eigen::Isometry3d test_pose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // object -> camera
  T.linear() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitY())).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.01, -0.02, 0.6);
  return T;
}

TEST(Camera, RenderedDepthBackProjectsOntoTheMesh) {
  TriMesh mesh = make_box({0.12, 0.08, 0.05});
  CameraIntrinsics K = test_camera();
  const Eigen::Isometry3d T = test_pose();
  auto depth_m = render_depth(mesh, K, T);
  auto dir = make_temp_dir("camera");
  write_depth_png(dir / "depth.png", depth_m, K);
  write_mask_png(dir / "mask.png", depth_m, K);
  // Camera pose in the object frame, so the cloud comes out in the mesh's frame before centring.
  K.camera_to_object = T.inverse();
  write_file_atomic(dir / "K.json", K.to_json().dump());

  CloudOptions opt;
  opt.voxel = 0.002;
  opt.centre = false;
  PointCloud cloud = cloud_from_files(dir / "depth.png", dir / "mask.png", dir / "K.json", opt);
  ASSERT_GT(cloud.raw_points, 2000u);
  EXPECT_LT(cloud.after_voxel, cloud.raw_points);
  EXPECT_GT(cloud.after_outliers, cloud.after_voxel * 9 / 10);
  ExactSdf exact(mesh, InsideMethod::kRay);
  double max_d = 0;
  for (const auto& p : cloud.points) max_d = std::max(max_d, exact.distance(p));
  // 1 mm depth quantisation at 0.6 m, plus voxel averaging over a curved-free surface (edges excepted).
  EXPECT_LT(max_d, 0.0025);
  // Centring subtracts the centroid; the offset is reported.
  CloudOptions centred = opt;
  centred.centre = true;
  PointCloud c2 = cloud_from_files(dir / "depth.png", dir / "mask.png", dir / "K.json", centred);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : c2.points) mean += p;
  EXPECT_LT((mean / double(c2.points.size())).norm(), 1e-9);
  EXPECT_LT((c2.offset - [&] { Eigen::Vector3d m = Eigen::Vector3d::Zero(); for (auto& p : cloud.points) m += p; return Eigen::Vector3d(m / double(cloud.points.size())); }()).norm(), 1e-9);
}

TEST(Camera, MaskSelectsAndOutliersAreRemoved) {
  TriMesh mesh = make_sphere(0.05, 4);
  CameraIntrinsics K = test_camera();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 0.5);
  auto depth_m = render_depth(mesh, K, T);
  std::vector<uint16_t> depth(depth_m.size());
  std::vector<uint8_t> mask(depth_m.size());
  for (size_t i = 0; i < depth.size(); ++i) depth[i] = uint16_t(std::lround(depth_m[i] * 1000)), mask[i] = depth_m[i] > 0;
  // Flying pixels: isolated far-away depths inside the mask.
  std::mt19937 rng(2);
  std::vector<size_t> fg;
  for (size_t i = 0; i < mask.size(); ++i)
    if (mask[i]) fg.push_back(i);
  for (int k = 0; k < 20; ++k) depth[fg[rng() % fg.size()]] = uint16_t(900 + 20 * k);
  // A background blob outside the mask must not appear.
  for (int v = 0; v < 20; ++v)
    for (int u = 0; u < 20; ++u) depth[size_t(v) * size_t(K.width) + size_t(u)] = 700;
  CloudOptions opt;
  opt.centre = false;
  PointCloud c = cloud_from_depth(depth, mask, K, opt);
  for (const auto& p : c.points) EXPECT_NEAR((p - T.translation()).norm(), 0.05, 0.003);
  // Without the mask the blob (400 px) shows up.
  PointCloud all = cloud_from_depth(depth, {}, K, opt);
  EXPECT_GT(all.after_outliers, c.after_outliers);
  // A wrong-size mask is bad input.
  EXPECT_THROW(cloud_from_depth(depth, std::vector<uint8_t>(10, 1), K, opt), InputError);
}

TEST(Camera, BadInputsNameTheFile) {
  auto dir = make_temp_dir("camera_bad");
  write_file_atomic(dir / "K.json", R"({"fx": 500, "fy": 500, "cx": 10})");
  try {
    CameraIntrinsics::load(dir / "K.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("K.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cy"), std::string::npos);
  }
  CameraIntrinsics K = test_camera();
  write_file_atomic(dir / "K2.json", K.to_json().dump());
  std::vector<float> d(size_t(K.width) * size_t(K.height), 0.5f);
  write_mask_png(dir / "eight_bit.png", d, K);  // 8-bit, not a depth image
  try {
    cloud_from_files(dir / "eight_bit.png", "", dir / "K2.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("eight_bit.png"), std::string::npos);
  }
}
