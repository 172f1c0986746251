#pragma once
// Builds test grasps for the parametric hand: the palm facing an object, each flexion joint closed in turn
// (FK + the object SDF) until its link or a distal one touches, so the fingers wrap the object.
#include <algorithm>
#include <string>
#include <vector>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/hand/procedural.hpp"
#include "eval/contact_shape.hpp"
#include "models/hand/functional.hpp"
#include "models/hand/hand_model.hpp"

namespace funco::eval::test {

struct TestHand {
  HandModel model;
  FunctionalHand functional;
};

inline TestHand make_parametric(const ParametricHandSpec& spec = {}) {
  TestHand h;
  h.model = parametric_hand(spec);
  h.functional = build_functional(h.model, parametric_hand_annotation_parsed(spec));
  return h;
}

// Deepest penetration of the samples of `links` (and all their descendants when `subtree`) at (T_w, q).
inline double links_penetration(const HandModel& m, const ContactShape& shape, const Pose& T_w, const Eigen::VectorXd& q,
                                const std::vector<int>& links) {
  static thread_local std::vector<SurfaceSample> cache;
  static thread_local const HandModel* cached = nullptr;
  if (cached != &m) {
    cache = sample_surface(m, 4000, 3, true);
    cached = &m;
  }
  FkWorkspace ws(m);
  forward_kinematics(m, T_w, q, ws);
  double deepest = -1e9;
  for (auto& s : cache)
    if (std::find(links.begin(), links.end(), s.link) != links.end())
      deepest = std::max(deepest, -shape.sdf(ws.link[s.link] * s.p));
  return deepest;
}

// Links at or below `link` in the tree.
inline std::vector<int> subtree(const HandModel& m, int link) {
  std::vector<int> out{link};
  for (size_t i = 0; i < m.links.size(); ++i)
    if (std::find(out.begin(), out.end(), m.links[i].parent) != out.end()) out.push_back(int(i));
  return out;
}

// Closes the flexion joints of the named fingers one after another, root side first: each joint grows
// from its current value until its link's subtree touches the shape, then `extra` rad more.
inline Eigen::VectorXd close_fingers(const HandModel& m, const ContactShape& shape, const Pose& T_w, Eigen::VectorXd q,
                                     const std::vector<std::string>& fingers, double extra = 0.05) {
  for (const auto& f : fingers)
    for (int j = 1; j <= 3; ++j) {
      int d = m.dof_index(f + "_j" + std::to_string(j));
      if (d < 0) continue;
      int link = -1;
      for (size_t i = 0; i < m.links.size(); ++i)
        if (m.links[i].dof == d && !m.links[i].mimic) link = int(i);
      auto sub = subtree(m, link);
      while (q[d] < m.upper[d] && links_penetration(m, shape, T_w, q, sub) < 0) q[d] = std::min(m.upper[d], q[d] + 0.01);
      q[d] = std::min(m.upper[d], q[d] + (links_penetration(m, shape, T_w, q, sub) >= 0 ? extra : 0.0));
    }
  return q;
}

// T_w placing the palm frame so that the object-frame point `centre_in_palm` (palm coordinates) is the
// object origin, with the palm x axis along object axis `palm_x_in_object` and palm y along `palm_y_in_object`.
inline Pose palm_pose(const Eigen::Vector3d& centre_in_palm, const Eigen::Vector3d& palm_x_in_object,
                      const Eigen::Vector3d& palm_y_in_object) {
  Pose T;
  T.R.col(0) = palm_x_in_object.normalized();
  T.R.col(1) = palm_y_in_object.normalized();
  T.R.col(2) = T.R.col(0).cross(T.R.col(1));
  T.t = -(T.R * centre_in_palm);
  return T;
}

}  // namespace funco::eval::test

namespace funco::eval::test {

struct Pinch {
  Pose T_w;
  Eigen::VectorXd q;
  double tip_gap = 0;  // distance between the tip centres
};

// Index-thumb pinch of a box of edge `size`: searches equal flexion angles a (index) and b (thumb) for tips
// (sphere centres) `size + 2 * tip radius` apart in front of the palm, then places the box between them with its
// x axis along the tip-to-tip line, so both tips touch opposite faces.
inline Pinch fingertip_pinch(const HandModel& m, double size, double tip_radius) {
  int it = m.link_index("index_tip"), tt = m.link_index("thumb_tip");
  FkWorkspace ws(m);
  Pinch best;
  double best_err = 1e9;
  for (double abd = -0.3; abd <= 0.3001; abd += 0.05)
  for (double a = 0; a <= 1.2; a += 0.02)
    for (double b = 0; b <= 1.2; b += 0.02) {
      Eigen::VectorXd q = Eigen::VectorXd::Zero(m.dof());
      q[m.dof_index("thumb_abd")] = abd;
      for (int j = 1; j <= 3; ++j) {
        q[m.dof_index("index_j" + std::to_string(j))] = a;
        q[m.dof_index("thumb_j" + std::to_string(j))] = b;
      }
      forward_kinematics(m, Pose::identity(), q, ws);
      Eigen::Vector3d pi = ws.link[it].t, pt = ws.link[tt].t;
      double gap = (pi - pt).norm();
      double err = std::abs(gap - (size + 2 * tip_radius));
      if (0.5 * (pi + pt).y() < 0.01 + size) err += 1;  // the box must clear the palm
      if (err < best_err) {
        best_err = err;
        best.q = q;
        best.tip_gap = gap;
        Pose box;  // box frame in palm coordinates
        box.t = 0.5 * (pi + pt);
        Eigen::Vector3d x = (pi - pt).normalized();
        Eigen::Vector3d y = Eigen::Vector3d::UnitY() - x * x.y();
        box.R.col(0) = x;
        box.R.col(1) = y.normalized();
        box.R.col(2) = x.cross(box.R.col(1));
        best.T_w = box.inverse();
      }
    }
  return best;
}

}  // namespace funco::eval::test
