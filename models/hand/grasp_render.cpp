#include "models/hand/grasp_render.hpp"

#include <opencv2/imgproc.hpp>

#include "models/render/canvas.hpp"

namespace funco {

cv::Mat render_grasp(const HandModel& m, const Pose& T_w, const Eigen::VectorXd& q, const std::vector<Eigen::Vector3d>& ov,
                     const std::vector<std::array<int, 3>>& ot, const std::string& title, int size,
                     const std::function<double(const Eigen::Vector3d&)>& object_sdf) {
  FkWorkspace ws(m);
  forward_kinematics(m, T_w, q, ws);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& v : ov) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  for (size_t k = 0; k < m.links.size(); ++k)
    for (const auto& v : m.links[k].collision.vertices) {
      Eigen::Vector3d w = ws.link[k] * v;
      lo = lo.cwiseMin(w), hi = hi.cwiseMax(w);
    }
  // Per link, its triangles clear of the object and those with a corner more than 0.5 mm inside it (each vertex
  // tested once, for both views).
  std::vector<std::vector<std::array<int, 3>>> clear(m.links.size()), sunk(m.links.size());
  for (size_t k = 0; k < m.links.size(); ++k) {
    const TriMesh& mesh = m.links[k].visual.empty() ? m.links[k].collision : m.links[k].visual;
    if (!object_sdf) {
      clear[k] = mesh.triangles;
      continue;
    }
    std::vector<char> deep(mesh.vertices.size());
    for (size_t v = 0; v < mesh.vertices.size(); ++v) deep[v] = object_sdf(ws.link[k] * mesh.vertices[v]) < -0.0005;
    for (const auto& t : mesh.triangles)
      (deep[size_t(t[0])] || deep[size_t(t[1])] || deep[size_t(t[2])] ? sunk[k] : clear[k]).push_back(t);
  }
  std::vector<cv::Mat> views;
  for (const Eigen::Vector3d& dir : {Eigen::Vector3d(-1, -0.6, -0.4), Eigen::Vector3d(0.6, 1, -0.3)}) {
    Canvas c(size, size, Canvas::look(dir, Eigen::Vector3d::UnitZ()), lo, hi);
    c.triangles(ov, ot, Pose::identity(), {90, 170, 230});
    for (size_t k = 0; k < m.links.size(); ++k) {
      const TriMesh& mesh = m.links[k].visual.empty() ? m.links[k].collision : m.links[k].visual;
      c.triangles(mesh.vertices, clear[k], ws.link[k], {150, 150, 150});
      c.triangles(mesh.vertices, sunk[k], ws.link[k], {40, 40, 220});
    }
    views.push_back(c.image().clone());
  }
  cv::Mat out;
  cv::hconcat(views, out);
  cv::putText(out, title, cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.45, {30, 30, 30}, 1, cv::LINE_AA);
  return out;
}

}  // namespace funco
