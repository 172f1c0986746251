#include "models/hand/grasp_gltf.hpp"

#include "models/hand/hand_render.hpp"
#include "models/mesh/covering.hpp"
#include "models/render/canvas.hpp"
#include "models/render/gltf.hpp"

namespace funco {

namespace {

gltf::Rgba rgba(const cv::Scalar& bgr, float alpha = 1) {
  return {float(bgr[2] / 255), float(bgr[1] / 255), float(bgr[0] / 255), alpha};
}

// Hand surface points deeper than kShownDepth are penetration (red); those from kShownDepth inside to kContactGap
// outside are the contact (green), as the simulator's contact model would feel them.
constexpr double kShownDepth = 0.0005, kContactGap = 0.0015;  // m
constexpr size_t kMaxShownPoints = 20000;

// Thins a point list out evenly to at most kMaxShownPoints: the picture, not the count, matters here.
void thin(std::vector<Eigen::Vector3d>& points) {
  if (points.size() <= kMaxShownPoints) return;
  std::vector<Eigen::Vector3d> kept;
  for (size_t i = 0; i < points.size(); i += points.size() / kMaxShownPoints + 1) kept.push_back(points[i]);
  points.swap(kept);
}

}  // namespace

std::string grasp_glb(const HandModel& m, const FunctionalHand& fh, const Pose& T_w, const std::vector<GraspScene>& scenes,
                      const TriMesh& object, const std::function<double(const Eigen::Vector3d&)>& object_sdf,
                      const std::string& extras_json) {
  gltf::GlbWriter w("funco export");
  const std::vector<cv::Scalar> colours = link_colours(m, fh);
  // The object in the PNG renders' colour (models/hand/grasp_render.cpp), a sand orange no digit uses.
  const int object_node = object.vertices.empty() ? -1 : w.add_mesh("object", object.vertices, object.triangles, rgba({90, 170, 230}));
  std::vector<std::vector<Eigen::Vector3d>> covering(m.links.size());  // only needed to colour points by the SDF
  if (object_sdf)
    for (size_t k = 0; k < m.links.size(); ++k) covering[k] = covering_points(m.links[k].geometry(), 0.001);
  FkWorkspace ws(m);
  for (const auto& scene : scenes) {
    forward_kinematics(m, T_w, m.clamp(scene.q), ws);
    std::vector<int> nodes;
    if (object_node >= 0) nodes.push_back(object_node);
    std::vector<Eigen::Vector3d> inside, contact;
    for (size_t k = 0; k < m.links.size(); ++k) {
      const TriMesh& g = m.links[k].visual.empty() ? m.links[k].collision : m.links[k].visual;
      if (g.vertices.empty()) continue;
      std::vector<Eigen::Vector3d> world;
      world.reserve(g.vertices.size());
      for (const auto& v : g.vertices) world.push_back(ws.link[k] * v);
      nodes.push_back(w.add_mesh(scene.name + "/" + m.links[k].name, world, g.triangles, rgba(colours[k])));
      for (const auto& p : covering[k]) {
        const Eigen::Vector3d x = ws.link[k] * p;
        const double d = object_sdf(x);
        if (d < -kShownDepth) inside.push_back(x);
        else if (d <= kContactGap) contact.push_back(x);
      }
    }
    thin(inside), thin(contact);
    if (!inside.empty()) nodes.push_back(w.add_points(scene.name + "/penetrating points", inside, {0.9f, 0.05f, 0.05f, 1}));
    if (!contact.empty()) nodes.push_back(w.add_points(scene.name + "/contact points", contact, {0.05f, 0.75f, 0.2f, 1}));
    w.add_scene(scene.name, nodes, extras_json);
  }
  return w.bytes();
}

}  // namespace funco
