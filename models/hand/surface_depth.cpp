#include "models/hand/surface_depth.hpp"

#include <algorithm>
#include <cmath>

#include "pipeline/core/error.hpp"

namespace funco {

namespace {

constexpr double kCell = 0.002;  // m, nearest-point grid of a link's covering points

// Outward unit normal of the triangle each point lies on (zero for a point on no triangle). The mesh's triangles are
// turned as a whole when it is wound inward (their area-weighted normals point at `centre`).
std::vector<Eigen::Vector3d> point_normals(const TriMesh& mesh, const std::vector<int>& tri, const Eigen::Vector3d& centre) {
  std::vector<Eigen::Vector3d> tn(mesh.num_triangles());
  double outward = 0;
  for (size_t t = 0; t < tn.size(); ++t) {
    const Eigen::Vector3d n = (mesh.corner(t, 1) - mesh.corner(t, 0)).cross(mesh.corner(t, 2) - mesh.corner(t, 0));
    outward += n.dot((mesh.corner(t, 0) + mesh.corner(t, 1) + mesh.corner(t, 2)) / 3 - centre);
    tn[t] = n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
  }
  const double sign = outward < 0 ? -1 : 1;
  std::vector<Eigen::Vector3d> out(tri.size(), Eigen::Vector3d::Zero());
  for (size_t k = 0; k < tri.size(); ++k)
    if (tri[k] >= 0) out[k] = sign * tn[size_t(tri[k])];
  return out;
}

}  // namespace

SurfaceDepth::SurfaceDepth(const HandModel& hand, const TriMesh& object_mesh, Sdf object_sdf, double radius)
    : hand_(hand), sdf_(std::move(object_sdf)), radius_(radius), links_(hand.links.size()) {
  if (object_mesh.empty()) throw InputError("SurfaceDepth: the object has no surface mesh");
  object_points_ = covering_points(object_mesh, radius);
  object_box_ = object_mesh.bbox();
  object_box_.min().array() -= 0.002;
  object_box_.max().array() += 0.002;
  for (size_t li = 0; li < hand.links.size(); ++li) {
    const TriMesh& mesh = hand.links[li].geometry();
    if (mesh.empty()) continue;
    LinkSurface& s = links_[li];
    std::vector<int> tri;
    s.points = covering_points(mesh, radius, &tri);
    s.hull = convex_hull(mesh.vertices);
    const Eigen::AlignedBox3d b = mesh.bbox();
    s.centre = b.center();
    s.ball = 0;
    for (auto& p : s.points) s.ball = std::max(s.ball, (p - s.centre).norm());
    s.normals = point_normals(mesh, tri, s.centre);
    bin_points(s, b);
  }
}

void SurfaceDepth::bin_points(LinkSurface& s, const Eigen::AlignedBox3d& box) {
  s.grid_lo = box.min();
  s.grid_n = ((box.max() - box.min()) / kCell).array().floor().cast<int>() + 1;
  const size_t cells = size_t(s.grid_n.prod());
  std::vector<int> cell_of(s.points.size());
  s.cell_start.assign(cells + 1, 0);
  for (size_t k = 0; k < s.points.size(); ++k) {
    Eigen::Vector3i c = ((s.points[k] - s.grid_lo) / kCell).array().floor().cast<int>();
    c = c.cwiseMax(0).cwiseMin(s.grid_n - Eigen::Vector3i::Ones());
    cell_of[k] = (c.z() * s.grid_n.y() + c.y()) * s.grid_n.x() + c.x();
    ++s.cell_start[size_t(cell_of[k]) + 1];
  }
  for (size_t c = 0; c < cells; ++c) s.cell_start[c + 1] += s.cell_start[c];
  s.cell_points.resize(s.points.size());
  std::vector<int> fill(s.cell_start.begin(), s.cell_start.end() - 1);
  for (size_t k = 0; k < s.points.size(); ++k) s.cell_points[size_t(fill[size_t(cell_of[k])]++)] = int(k);
}

std::pair<double, int> SurfaceDepth::depth_inside(const LinkSurface& s, const Eigen::Vector3d& p, double h) const {
  // The covering points within h + radius: a point inside the link is within its depth (<= h) of the surface,
  // hence within that plus the covering radius of a covering point. None there: p lies in a hollow of the hull.
  const double reach = h + radius_;
  const Eigen::Vector3i c0 = (((p - s.grid_lo).array() - reach) / kCell).floor().cast<int>().matrix().cwiseMax(0);
  const Eigen::Vector3i c1 =
      (((p - s.grid_lo).array() + reach) / kCell).floor().cast<int>().matrix().cwiseMin(s.grid_n - Eigen::Vector3i::Ones());
  auto for_each_point = [&](auto&& f) {
    for (int z = c0.z(); z <= c1.z(); ++z)
      for (int y = c0.y(); y <= c1.y(); ++y)
        for (int x = c0.x(); x <= c1.x(); ++x) {
          const size_t c = size_t((z * s.grid_n.y() + y) * s.grid_n.x() + x);
          for (int k = s.cell_start[c]; k < s.cell_start[c + 1]; ++k) f(size_t(s.cell_points[size_t(k)]));
        }
  };
  double best = reach * reach;
  int nearest = -1;
  for_each_point([&](size_t k) {
    if (double d2 = (s.points[k] - p).squaredNorm(); d2 < best) best = d2, nearest = int(k);
  });
  if (nearest < 0) return {0, -1};
  // Inside when p lies behind most of the surface points about as near as the nearest one: a single point's normal
  // is ambiguous on edges, corners and the coincident faces of overlapping parts.
  const double near = std::sqrt(best) + 2 * radius_;
  int behind = 0, in_front = 0;
  for_each_point([&](size_t k) {
    const Eigen::Vector3d v = p - s.points[k];
    if (v.squaredNorm() > near * near) return;
    const double side = v.dot(s.normals[k]);
    behind += side < 0, in_front += side > 0;
  });
  if (behind <= in_front) return {0, -1};
  return {std::min(h, std::sqrt(best)), nearest};
}

size_t SurfaceDepth::hand_points() const {
  size_t n = 0;
  for (auto& l : links_) n += l.points.size();
  return n;
}

template <class Visit>
void SurfaceDepth::scan(const Pose& T_w, const Eigen::VectorXd& q, const std::vector<int>& links, double floor,
                        Visit&& visit) const {
  FkWorkspace ws(hand_);
  forward_kinematics(hand_, T_w, hand_.clamp(q), ws);
  for (size_t li = 0; li < links_.size(); ++li) {
    if (!links.empty() && std::find(links.begin(), links.end(), int(li)) == links.end()) continue;
    const LinkSurface& s = links_[li];
    if (s.ball < 0) continue;
    const Pose& X = ws.link[li];
    if (object_box_.exteriorDistance(X * s.centre) > s.ball) continue;  // the link is clear of the object's box
    // Hand surface inside the object.
    for (size_t k = 0; k < s.points.size(); ++k) {
      const Eigen::Vector3d x = X * s.points[k];
      if (!object_box_.contains(x)) continue;
      if (double d = -sdf_(x); d > floor) {
        floor = visit(Overlap{int(li), false, d, s.points[k], s.normals[k], x});
        if (floor == std::numeric_limits<double>::infinity()) return;
      }
    }
    // Object surface inside the link's hull (a thin part of the object can lie wholly inside a link).
    if (!s.hull.solid()) continue;
    const Eigen::Vector3d c = X * s.hull.centre;
    const double r2 = s.hull.radius * s.hull.radius;
    for (const auto& p : object_points_) {
      if ((p - c).squaredNorm() > r2) continue;
      const Eigen::Vector3d local = X.R.transpose() * (p - X.t);
      double h;
      if (!s.hull.deeper_than(local, floor, h)) continue;  // the mesh depth is at most the hull's
      if (auto [d, k] = depth_inside(s, local, h); d > floor) {
        floor = visit(Overlap{int(li), true, d, s.points[size_t(k)], s.normals[size_t(k)], p});
        if (floor == std::numeric_limits<double>::infinity()) return;
      }
    }
  }
}

Penetration SurfaceDepth::measure(const Pose& T_w, const Eigen::VectorXd& q, const std::vector<int>& links,
                                  double stop_above) const {
  Penetration out;
  scan(T_w, q, links, 0.0, [&](const Overlap& o) {
    out = {o.depth, o.link, o.object_side};
    return o.depth > stop_above ? std::numeric_limits<double>::infinity() : o.depth;
  });
  return out;
}

std::vector<Overlap> SurfaceDepth::overlaps(const Pose& T_w, const Eigen::VectorXd& q, double min_depth) const {
  if (!(min_depth > 0)) throw InputError("SurfaceDepth::overlaps: min_depth must be > 0");
  std::vector<Overlap> out;
  scan(T_w, q, {}, min_depth, [&](const Overlap& o) {
    out.push_back(o);
    return min_depth;
  });
  return out;
}

}  // namespace funco
