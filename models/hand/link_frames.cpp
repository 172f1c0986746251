#include "models/hand/link_frames.hpp"

#include <cmath>

namespace funco {

Eigen::VectorXd open_pose(const HandModel& m) { return m.clamp(Eigen::VectorXd::Zero(m.dof())); }

std::string nearest_axis(const Eigen::Vector3d& v, double* cosine) {
  if (cosine) *cosine = 0;
  const double n = v.norm();
  if (!(n > 0)) return "";
  int k = 0;
  v.cwiseAbs().maxCoeff(&k);
  if (cosine) *cosine = std::abs(v[k]) / n;
  return std::string(v[k] < 0 ? "-" : "+") + "xyz"[k];
}

std::vector<LinkFrame> link_frames(const HandModel& m, const Eigen::VectorXd& q) {
  FkWorkspace ws(m);
  forward_kinematics(m, Pose::identity(), q, ws);
  std::vector<LinkFrame> out(m.links.size());
  for (size_t k = 0; k < m.links.size(); ++k) {
    const Link& l = m.links[k];
    LinkFrame& f = out[k];
    f.index = int(k);
    f.link = l.name;
    f.pose = ws.link[k];
    if (l.parent >= 0) {
      f.parent = m.links[size_t(l.parent)].name;
      f.joint = l.joint;
      f.joint_type = l.type == JointType::Fixed ? "fixed" : l.type == JointType::Revolute ? "revolute" : "prismatic";
      if (l.type != JointType::Fixed) f.joint_axis = l.axis;  // the joint frame turns about it, so it is the link's too
      if (!out[size_t(l.parent)].has_child) {
        out[size_t(l.parent)].has_child = true;
        out[size_t(l.parent)].child_offset = ws.link[size_t(l.parent)].inverse() * ws.link[k].t;
      }
    }
    f.dof = l.dof, f.mimic = l.mimic;
    if (l.dof >= 0) {
      f.q = q[l.dof], f.lower = m.lower[l.dof], f.upper = m.upper[l.dof];
      f.clamped = f.q != 0;
    }
    const TriMesh& g = l.geometry();
    if (!g.vertices.empty()) {
      f.has_geometry = true;
      f.extent_lo = f.extent_hi = g.vertices[0];
      for (const auto& v : g.vertices) f.extent_lo = f.extent_lo.cwiseMin(v), f.extent_hi = f.extent_hi.cwiseMax(v);
    }
  }
  return out;
}

}  // namespace funco
