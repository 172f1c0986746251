#pragma once
// Real-camera input: depth image (16-bit PNG) + object mask (8-bit PNG, non-zero = object) + pinhole
// intrinsics (JSON, see docs/objects.md) -> object point cloud, voxel down-sampled, outliers removed,
// centred. Also a small z-buffer renderer (depth of a mesh seen by the camera) for tests and demos.
#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "models/mesh/mesh.hpp"

namespace funco::object {

struct CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  double depth_scale = 0.001;  // metres per depth unit (millimetres by default)
  // Optional pose of the camera in the object (or world) frame; identity when absent.
  Eigen::Isometry3d camera_to_object = Eigen::Isometry3d::Identity();

  static CameraIntrinsics from_json(const nlohmann::json& j, const std::string& where);  // InputError naming where
  static CameraIntrinsics load(const std::filesystem::path& path);
  nlohmann::json to_json() const;
};

struct CloudOptions {
  double min_depth = 0.05, max_depth = 5.0;  // metres; outside = invalid pixel
  double voxel = 0.002;                      // down-sampling voxel (m); 0 = off
  double outlier_radius = 0;                 // radius-outlier removal radius (m); 0 = 3 x voxel (or 6 mm)
  int min_neighbors = 4;                     // a point with fewer neighbours within the radius is dropped
  bool centre = true;                        // subtract the centroid (object frame = centred cloud)
};

struct PointCloud {
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // centroid subtracted (in the camera_to_object frame)
  size_t raw_points = 0, after_voxel = 0, after_outliers = 0;
};

// depth: width*height row-major raw units; mask: same size, non-zero = object (empty = every pixel).
PointCloud cloud_from_depth(const std::vector<uint16_t>& depth, const std::vector<uint8_t>& mask, const CameraIntrinsics& K,
                            const CloudOptions& opt = {});
// Reads the PNGs (OpenCV) and intrinsics; InputError naming the file for a wrong bit depth, size or format.
PointCloud cloud_from_files(const std::filesystem::path& depth_png, const std::filesystem::path& mask_png,
                            const std::filesystem::path& intrinsics_json, const CloudOptions& opt = {});
void save_xyz(const std::filesystem::path& path, const PointCloud& cloud);  // "x y z" per line, atomic

// Depth in metres per pixel (0 = background) of a mesh placed at T_camera_object (object -> camera),
// camera looking along +z, image y down (OpenCV convention).
std::vector<float> render_depth(const TriMesh& mesh, const CameraIntrinsics& K, const Eigen::Isometry3d& T_camera_object);
void write_depth_png(const std::filesystem::path& path, const std::vector<float>& depth_m, const CameraIntrinsics& K);
void write_mask_png(const std::filesystem::path& path, const std::vector<float>& depth_m, const CameraIntrinsics& K);

}  // namespace funco::object
