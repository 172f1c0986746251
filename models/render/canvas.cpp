#include "models/render/canvas.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco {

Canvas::Canvas(int w, int h, const Eigen::Matrix3d& view, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi)
    : img_(h, w, CV_8UC3, cv::Scalar(250, 250, 250)), depth_(h, w, CV_64F, cv::Scalar(-1e300)), view_(view) {
  // Fit the projected bounding box (all 8 corners) with a margin.
  Eigen::Vector2d pmin(1e300, 1e300), pmax(-1e300, -1e300);
  for (int i = 0; i < 8; ++i) {
    Eigen::Vector3d c(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
    Eigen::Vector3d v = view_ * c;
    pmin = pmin.cwiseMin(v.head<2>());
    pmax = pmax.cwiseMax(v.head<2>());
  }
  Eigen::Vector2d ext = (pmax - pmin).cwiseMax(1e-9);
  scale_ = 0.88 * std::min(w / ext.x(), h / ext.y());
  Eigen::Vector2d mid = 0.5 * (pmin + pmax);
  offset_ = {w / 2.0 - scale_ * mid.x(), h / 2.0 - scale_ * mid.y(), 0};
}

Eigen::Matrix3d Canvas::look(const Eigen::Vector3d& dir, const Eigen::Vector3d& up) {
  Eigen::Vector3d toward = -dir.normalized();           // axis pointing at the viewer
  Eigen::Vector3d down = -(up - up.dot(toward) * toward).normalized();
  Eigen::Vector3d right = down.cross(toward);
  Eigen::Matrix3d V;
  V.row(0) = right;
  V.row(1) = down;
  V.row(2) = toward;
  return V;
}

Eigen::Vector3d Canvas::project(const Eigen::Vector3d& p) const {
  Eigen::Vector3d v = view_ * p;
  return {scale_ * v.x() + offset_.x(), scale_ * v.y() + offset_.y(), v.z()};
}

void Canvas::triangles(const std::vector<Eigen::Vector3d>& V, const std::vector<std::array<int, 3>>& F, const Pose& T,
                       const cv::Scalar& bgr) {
  if (F.empty()) return;
  const Eigen::Vector3d light = Eigen::Vector3d(-0.3, -0.5, 1).normalized();  // in view coordinates
  std::vector<Eigen::Vector3d> P(V.size());
  for (size_t i = 0; i < V.size(); ++i) P[i] = project(T * V[i]);
  for (const auto& f : F) {
    const Eigen::Vector3d &a = P[f[0]], &b = P[f[1]], &c = P[f[2]];
    Eigen::Vector3d n = (view_ * (T.R * (V[f[1]] - V[f[0]]).cross(V[f[2]] - V[f[0]])));
    if (n.norm() == 0) continue;
    double shade = 0.35 + 0.65 * std::abs(n.normalized().dot(light));
    cv::Vec3b col(cv::saturate_cast<uchar>(bgr[0] * shade), cv::saturate_cast<uchar>(bgr[1] * shade),
                  cv::saturate_cast<uchar>(bgr[2] * shade));
    int x0 = std::max(0, int(std::floor(std::min({a.x(), b.x(), c.x()})))),
        x1 = std::min(img_.cols - 1, int(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    int y0 = std::max(0, int(std::floor(std::min({a.y(), b.y(), c.y()})))),
        y1 = std::min(img_.rows - 1, int(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-12) continue;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        double px = x + 0.5, py = y + 0.5;
        double w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
        double w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
        double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        double z = w0 * a.z() + w1 * b.z() + w2 * c.z();
        double& d = depth_.at<double>(y, x);
        if (z <= d) continue;
        d = z;
        img_.at<cv::Vec3b>(y, x) = col;
      }
  }
}

void Canvas::points(const std::vector<Eigen::Vector3d>& world, const cv::Scalar& bgr, int radius) {
  for (const auto& p : world) {
    Eigen::Vector3d s = project(p);
    cv::circle(img_, cv::Point(int(s.x()), int(s.y())), radius, bgr, cv::FILLED, cv::LINE_AA);
  }
}

void Canvas::line(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const cv::Scalar& bgr, int thickness) {
  Eigen::Vector3d pa = project(a), pb = project(b);
  cv::line(img_, cv::Point(int(pa.x()), int(pa.y())), cv::Point(int(pb.x()), int(pb.y())), bgr, thickness, cv::LINE_AA);
}

void Canvas::text(const std::string& s, int x, int y, double scale, const cv::Scalar& bgr) {
  cv::putText(img_, s, cv::Point(x, y), cv::FONT_HERSHEY_SIMPLEX, scale, bgr, 1, cv::LINE_AA);
}

void Canvas::label(const Eigen::Vector3d& world, const std::string& s, double scale, const cv::Scalar& bgr) {
  const Eigen::Vector3d p = project(world);
  text(s, int(std::lround(p.x())) + 3, int(std::lround(p.y())) - 3, scale, bgr);
}

cv::Scalar palette(int i) {
  static const cv::Scalar colors[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},  {40, 39, 214},
                                      {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {127, 127, 127},
                                      {34, 189, 188}, {207, 190, 23}};
  return colors[((i % 10) + 10) % 10];
}

void write_png(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) fail_input(path, "could not encode PNG");
  write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()));
}

}  // namespace funco
