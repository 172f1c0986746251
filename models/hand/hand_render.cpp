#include "models/hand/hand_render.hpp"

#include <algorithm>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "models/render/canvas.hpp"

namespace funco {

std::vector<cv::Scalar> link_colours(const HandModel& m, const FunctionalHand& fh) {
  std::vector<cv::Scalar> colours(m.links.size(), cv::Scalar(200, 200, 200));
  for (size_t i = 0; i < fh.parts.size(); ++i)
    for (int k : fh.parts[i].links) colours[size_t(k)] = i == 0 ? cv::Scalar(160, 160, 160) : palette(int(fh.parts[i].digit));
  return colours;
}

cv::Mat render_functional_hand(const HandModel& m, const FunctionalHand& fh, const Eigen::VectorXd& q, int size) {
  FkWorkspace ws(m);
  forward_kinematics(m, Pose::identity(), q, ws);
  std::vector<Pose> poses;
  part_poses(fh, ws, poses);
  const std::vector<cv::Scalar> colours = link_colours(m, fh);

  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (size_t k = 0; k < m.links.size(); ++k)
    for (const auto& v : m.links[k].visual.vertices) {
      Eigen::Vector3d w = ws.link[k] * v;
      lo = lo.cwiseMin(w), hi = hi.cwiseMax(w);
    }
  double axis_len = 0.12 * (hi - lo).norm();
  const Pose& wrist = poses[0];
  Eigen::Vector3d f = wrist.R.col(0), c = wrist.R.col(1), l = wrist.R.col(2);

  std::vector<cv::Mat> views;
  for (auto [dir, title] : {std::pair{Eigen::Vector3d(-c), "palm view"}, std::pair{Eigen::Vector3d(-l), "side view"}}) {
    Canvas cv(size, size, Canvas::look(dir, f), lo, hi);
    for (size_t k = 0; k < m.links.size(); ++k)
      cv.triangles(m.links[k].visual.vertices, m.links[k].visual.triangles, ws.link[k], colours[k]);
    for (size_t i = 0; i < fh.parts.size(); ++i) {
      std::vector<Eigen::Vector3d> region;
      for (size_t j = 0; j < fh.parts[i].cloud.size(); ++j)
        if (fh.parts[i].region_weight[j] > 0) region.push_back(poses[i] * fh.parts[i].cloud[j]);
      cv.points(region, {20, 20, 20}, 1);
    }
    for (const auto& P : poses) {
      cv.line(P.t, P.t + axis_len * P.R.col(0), {0, 0, 230});
      cv.line(P.t, P.t + axis_len * P.R.col(1), {0, 170, 0});
      cv.line(P.t, P.t + axis_len * P.R.col(2), {230, 60, 0});
    }
    cv.text(fh.hand + " - " + title, 8, 18);
    views.push_back(cv.image().clone());
  }
  cv::Mat out;
  cv::hconcat(views, out);
  int y = out.rows - 10;
  int x = 8;
  for (int d = 1; d < kDigits; ++d) {
    cv::rectangle(out, cv::Rect(x, y - 10, 10, 10), palette(d), cv::FILLED);
    cv::putText(out, digit_name(Digit(d)), cv::Point(x + 14, y), cv::FONT_HERSHEY_SIMPLEX, 0.4, {30, 30, 30}, 1, cv::LINE_AA);
    x += 80;
  }
  cv::putText(out, "axes: forward red, closing green, lateral blue; dots: interaction regions", cv::Point(x + 10, y),
              cv::FONT_HERSHEY_SIMPLEX, 0.4, {30, 30, 30}, 1, cv::LINE_AA);
  return out;
}

cv::Mat render_link_frames(const HandModel& m, const Eigen::VectorXd& q, int size) {
  FkWorkspace ws(m);
  forward_kinematics(m, Pose::identity(), q, ws);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (size_t k = 0; k < m.links.size(); ++k) {
    lo = lo.cwiseMin(ws.link[k].t), hi = hi.cwiseMax(ws.link[k].t);
    for (const auto& v : m.links[k].visual.vertices) {
      Eigen::Vector3d w = ws.link[k] * v;
      lo = lo.cwiseMin(w), hi = hi.cwiseMax(w);
    }
  }
  const double axis_len = 0.06 * std::max((hi - lo).norm(), 1e-3);
  std::vector<cv::Mat> views;
  // Canvas::look puts the viewer on the -dir side: these views are from +x, +y and +z.
  const std::pair<Eigen::Vector3d, const char*> dirs[] = {{-Eigen::Vector3d::UnitX(), "from +x"},
                                                          {-Eigen::Vector3d::UnitY(), "from +y"},
                                                          {-Eigen::Vector3d::UnitZ(), "from +z"}};
  for (const auto& [dir, title] : dirs) {
    const Eigen::Vector3d up = dir.z() != 0 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
    Canvas cv(size, size, Canvas::look(dir, up), lo, hi);
    for (size_t k = 0; k < m.links.size(); ++k)
      cv.triangles(m.links[k].visual.vertices, m.links[k].visual.triangles, ws.link[k], {215, 215, 215});
    for (size_t k = 0; k < m.links.size(); ++k) {
      const Pose& P = ws.link[k];
      cv.line(P.t, P.t + axis_len * P.R.col(0), {0, 0, 230});
      cv.line(P.t, P.t + axis_len * P.R.col(1), {0, 170, 0});
      cv.line(P.t, P.t + axis_len * P.R.col(2), {230, 60, 0});
    }
    for (size_t k = 0; k < m.links.size(); ++k) cv.label(ws.link[k].t, std::to_string(k));
    cv.text(std::string("view ") + title, 8, 18);
    views.push_back(cv.image().clone());
  }
  cv::Mat out;
  cv::hconcat(views, out);
  cv::putText(out, m.name + ": link axes x red, y green, z blue, in the open pose; numbers: link index", cv::Point(8, out.rows - 10),
              cv::FONT_HERSHEY_SIMPLEX, 0.4, {30, 30, 30}, 1, cv::LINE_AA);
  return out;
}

}  // namespace funco
