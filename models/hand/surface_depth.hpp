#pragma once
// The penetration of a hand pose into an object, measured on the real surfaces (issue 27; docs/simulation.md,
// "Penetration"): the deepest point of the hand's collision geometry inside the object, or of the object's surface
// inside a link. Both surfaces are covered by points within `radius` of every surface point (covering_points), so
// the reading is at most `radius` below the true depth of the meshes, whatever the sampling of the contact model.
// The object counts by its signed distance; a link by its mesh: an object point inside the link's convex hull is
// inside the link when it lies behind the link surface at the nearest covering point (that point's triangle
// normal), and its depth is then the distance to that point (exact to `radius`), capped by the hull depth. So a
// concave link (a cupped palm) does not count the object resting in its hollow.
// One measure for the evaluator's validity rule, the training-set filter, the synthesiser and the reports.
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "models/hand/hand_model.hpp"
#include "models/mesh/covering.hpp"

namespace funco {

// The validity rule: a grasp deeper than this at its pose is not physically valid (DexGraspBench fails > 1 cm).
constexpr double kMaxValidPenetration = 0.005;  // m
// Covering radius of the depth measure: readings are exact to this bound (plus the object SDF's own error).
constexpr double kDepthResolution = 0.001;  // m

struct Penetration {
  double depth = 0;           // m, >= 0
  int link = -1;              // the link holding the deepest point, -1 when nothing overlaps
  bool object_side = false;   // true: an object surface point inside that link's hull was deepest
};

// One place where the hand and the object overlap (SurfaceDepth::overlaps): a hand surface point inside the object,
// or an object surface point inside a link, with what a solver needs to push them apart.
struct Overlap {
  int link = -1;
  bool object_side = false;
  double depth = 0;                                     // m
  Eigen::Vector3d link_point = Eigen::Vector3d::Zero();   // link frame: the hand point, or the link surface point
                                                          // nearest the object point (object side)
  Eigen::Vector3d link_normal = Eigen::Vector3d::Zero();  // link frame: outward normal of the link at link_point
  Eigen::Vector3d object_point = Eigen::Vector3d::Zero(); // object frame: the object point (object side), or
                                                          // where the hand point is (hand side)
};

class SurfaceDepth {
 public:
  using Sdf = std::function<double(const Eigen::Vector3d&)>;  // object frame, negative inside
  // The hand's links (collision mesh, visual if none) and the object's closed surface mesh. InputError for an
  // empty object mesh or a bad radius.
  SurfaceDepth(const HandModel& hand, const TriMesh& object_mesh, Sdf object_sdf, double radius = kDepthResolution);
  // The hand at (T_w, q) in the object frame; q is clamped to the joint limits, as the hand cannot leave them.
  // links: only these links count (all when empty). stop_above: return at the first point deeper than this (a
  // rejection test needs no more: the depth returned is then > stop_above but not necessarily the deepest).
  Penetration measure(const Pose& T_w, const Eigen::VectorXd& q, const std::vector<int>& links = {},
                      double stop_above = std::numeric_limits<double>::infinity()) const;
  // Every covering point deeper than min_depth (> 0), both sides, same rule as measure(): its deepest entry is
  // measure()'s depth whenever that exceeds min_depth.
  std::vector<Overlap> overlaps(const Pose& T_w, const Eigen::VectorXd& q, double min_depth) const;
  double radius() const { return radius_; }
  size_t hand_points() const;
  size_t object_points() const { return object_points_.size(); }

 private:
  struct LinkSurface {
    std::vector<Eigen::Vector3d> points;   // link frame
    std::vector<Eigen::Vector3d> normals;  // outward normal of the triangle each point lies on
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double ball = -1;                      // radius of the points' bounding ball about centre; < 0: no geometry
    ConvexHull hull;                       // link frame
    // Points binned in a uniform grid over their box (cell edge kCell), for nearest-point queries.
    Eigen::Vector3d grid_lo = Eigen::Vector3d::Zero();
    Eigen::Vector3i grid_n = Eigen::Vector3i::Zero();
    std::vector<int> cell_start, cell_points;  // CSR: points of cell c are cell_points[cell_start[c] .. [c+1])
  };
  // Bins s.points in a uniform grid over `box` (their bounding box).
  static void bin_points(LinkSurface& s, const Eigen::AlignedBox3d& box);
  // Depth of link-frame point p inside the link (0 when outside), given its hull depth h > 0, and the covering
  // point nearest p (index into s.points; -1 when outside).
  std::pair<double, int> depth_inside(const LinkSurface& s, const Eigen::Vector3d& p, double h) const;
  // Calls visit(overlap) for every covering point deeper than `floor`; visit returns the next floor (+inf stops).
  template <class Visit>
  void scan(const Pose& T_w, const Eigen::VectorXd& q, const std::vector<int>& links, double floor, Visit&& visit) const;
  const HandModel& hand_;
  Sdf sdf_;
  double radius_;
  std::vector<LinkSurface> links_;
  std::vector<Eigen::Vector3d> object_points_;
  Eigen::AlignedBox3d object_box_;        // of the object mesh, grown by 2 mm: sdf >= 0 outside it
};

}  // namespace funco
