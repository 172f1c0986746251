#pragma once
// Small software rasteriser (OpenCV images): orthographic view, z-buffer, Lambert shading. Enough to let a
// person check an annotation or a grasp by eye; used by `funco annotate --render` and the reports.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "models/geometry/pose.hpp"

namespace funco {

class Canvas {
 public:
  // view: rows are the image right, image down and toward-viewer axes in world coordinates.
  Canvas(int width, int height, const Eigen::Matrix3d& view, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);

  void triangles(const std::vector<Eigen::Vector3d>& V, const std::vector<std::array<int, 3>>& F, const Pose& T,
                 const cv::Scalar& bgr);
  void points(const std::vector<Eigen::Vector3d>& world, const cv::Scalar& bgr, int radius = 1);
  void line(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const cv::Scalar& bgr, int thickness = 2);
  void text(const std::string& s, int x, int y, double scale = 0.45, const cv::Scalar& bgr = {30, 30, 30});
  // Text next to a world point, drawn over everything (labels of link frames).
  void label(const Eigen::Vector3d& world, const std::string& s, double scale = 0.35, const cv::Scalar& bgr = {30, 30, 30});

  const cv::Mat& image() const { return img_; }
  // A view looking along -dir with `up` toward the top of the image.
  static Eigen::Matrix3d look(const Eigen::Vector3d& dir, const Eigen::Vector3d& up);

 private:
  Eigen::Vector3d project(const Eigen::Vector3d& p) const;  // pixel x, y and depth (larger = nearer)
  cv::Mat img_;
  cv::Mat depth_;
  Eigen::Matrix3d view_;
  Eigen::Vector3d offset_;
  double scale_;
};

// Distinct colour per index (parts, methods, hands).
cv::Scalar palette(int i);

// Writes a PNG atomically; InputError naming the file if OpenCV cannot encode it.
void write_png(const std::string& path, const cv::Mat& img);

}  // namespace funco
