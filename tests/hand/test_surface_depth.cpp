// The penetration measure of the validity rule against independent computations: brute-force nearest points for
// the covering bound, closed forms for the hull distance and for a hand pushed a known distance into a box.
#include <gtest/gtest.h>

#include <random>

#include "datasets/hand/hand_registry.hpp"
#include "models/hand/surface_depth.hpp"
#include "models/mesh/covering.hpp"
#include "pipeline/core/error.hpp"

namespace funco {
namespace {

using Eigen::Vector3d;

// Uniform random point on triangle t.
Vector3d on_triangle(const TriMesh& m, size_t t, std::mt19937_64& rng) {
  double u = uniform01(rng), v = uniform01(rng);
  if (u + v > 1) u = 1 - u, v = 1 - v;
  return m.corner(t, 0) + u * (m.corner(t, 1) - m.corner(t, 0)) + v * (m.corner(t, 2) - m.corner(t, 0));
}

double nearest(const std::vector<Vector3d>& pts, const Vector3d& x) {
  double best = INFINITY;
  for (auto& p : pts) best = std::min(best, (p - x).norm());
  return best;
}

TEST(Covering, EveryPointOfEveryTriangleIsWithinTheRadius) {
  TriMesh skinny;  // an obtuse sliver, an acute triangle and a right one sharing an edge
  skinny.vertices = {{0, 0, 0}, {0.02, 0, 0}, {0.01, 0.0004, 0}, {0.01, -0.015, 0}, {0, 0.02, 0.005}};
  skinny.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 2, 4}};
  for (const TriMesh& m : {make_box(Vector3d(0.03, 0.01, 0.02)), make_sphere(0.02, 2), skinny}) {
    for (double r : {0.001, 0.0025}) {
      auto pts = covering_points(m, r);
      std::mt19937_64 rng(3);
      double worst = 0;
      for (size_t t = 0; t < m.num_triangles(); ++t)
        for (int k = 0; k < 200; ++k) worst = std::max(worst, nearest(pts, on_triangle(m, t, rng)));
      EXPECT_LE(worst, r) << m.num_triangles() << " triangles, r " << r;
      EXPECT_GT(worst, 0.3 * r);  // not absurdly dense either
    }
  }
  EXPECT_THROW(covering_points(skinny, 0), InputError);
  EXPECT_THROW(covering_points(skinny, NAN), InputError);
}

TEST(Covering, HullSignedDistanceIsExactInsideAndFlatSetsAreNotSolid) {
  const Vector3d half(0.02, 0.01, 0.03);
  auto box = make_box(2 * half);
  ConvexHull h = convex_hull(box.vertices);
  ASSERT_TRUE(h.solid());
  EXPECT_NEAR(h.volume, 8 * half.prod(), 1e-12);
  std::mt19937_64 rng(5);
  for (int k = 0; k < 100; ++k) {
    Vector3d p(half.x() * (2 * uniform01(rng) - 1), half.y() * (2 * uniform01(rng) - 1), half.z() * (2 * uniform01(rng) - 1));
    double inside = (half - p.cwiseAbs()).minCoeff();  // distance to the nearest face
    EXPECT_NEAR(h.signed_distance(p), -inside, 1e-12);
  }
  EXPECT_GT(h.signed_distance(Vector3d(0.05, 0, 0)), 0);
  for (int k = 0; k < 200; ++k) {  // deeper_than agrees with the signed distance
    Vector3d p = 1.5 * Vector3d(half.x() * (2 * uniform01(rng) - 1), half.y() * (2 * uniform01(rng) - 1), half.z() * (2 * uniform01(rng) - 1));
    for (double floor : {0.0, 0.002, 0.005}) {
      double d = -1;
      const bool deeper = h.deeper_than(p, floor, d);
      EXPECT_EQ(deeper, -h.signed_distance(p) > floor);
      if (deeper) {
        EXPECT_EQ(d, -h.signed_distance(p));
      }
    }
  }
  std::vector<Vector3d> flat = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0.5, 0.2, 0}};
  EXPECT_FALSE(convex_hull(flat).solid());
  EXPECT_FALSE(convex_hull({{0, 0, 0}, {1, 0, 0}}).solid());
}

// A sharp box: exact signed distance.
double box_sdf(const Vector3d& half, const Vector3d& p) {
  Vector3d d = p.cwiseAbs() - half;
  return d.cwiseMax(0).norm() + std::min(d.maxCoeff(), 0.0);
}

TEST(SurfaceDepth, MatchesABruteForceOverDenseRandomSamplesWithinTheRadius) {
  auto h = load_hand("", "parametric");
  const Vector3d half(0.02, 0.02, 0.02);
  SurfaceDepth depth(h.model, make_box(2 * half), [&](const Vector3d& p) { return box_sdf(half, p); });
  EXPECT_GT(depth.hand_points(), 1000u);
  std::mt19937_64 rng(9);
  auto dense = sample_surface(h.model, 200000, 17, true);
  FkWorkspace ws(h.model);
  int deep_cases = 0;
  for (int k = 0; k < 12; ++k) {
    // Random wrist poses near the box, mid joint values.
    Pose T;
    T.R = Eigen::AngleAxisd(6.28 * uniform01(rng), Vector3d(uniform01(rng), uniform01(rng), 1).normalized()).toRotationMatrix();
    T.t = Vector3d(0.06 * (uniform01(rng) - 0.5), 0.06 * (uniform01(rng) - 0.5), 0.06 * (uniform01(rng) - 0.5));
    Eigen::VectorXd q = h.model.mid();
    forward_kinematics(h.model, T, q, ws);
    double brute = 0;
    for (auto& s : dense) brute = std::max(brute, -box_sdf(half, ws.link[size_t(s.link)] * s.p));
    Penetration p = depth.measure(T, q);
    // The hand side alone covers its surfaces within the radius; the object side can only add depth.
    EXPECT_GE(p.depth, brute - depth.radius()) << k;
    // A rejection test (stop_above) gives the same verdict; below the bound it is the full measure.
    for (double bound : {0.0, 0.002, 0.004, 1.0}) {
      Penetration early = depth.measure(T, q, {}, bound);
      EXPECT_EQ(early.depth > bound, p.depth > bound) << k << " " << bound;
      if (p.depth <= bound) {
        EXPECT_EQ(early.depth, p.depth) << k;
      }
    }
    deep_cases += brute > 0.003;
    // overlaps(): every covering point deeper than the floor, the deepest being measure()'s; each hand point is
    // at its stated depth in the box (closed form) and each object point lies behind its link point's surface.
    const double floor = 0.0005;
    auto found = depth.overlaps(T, q, floor);
    double deepest = 0;
    for (const Overlap& o : found) {
      EXPECT_GT(o.depth, floor);
      deepest = std::max(deepest, o.depth);
      const Pose& X = ws.link[size_t(o.link)];
      if (!o.object_side) {
        EXPECT_NEAR(-box_sdf(half, X * o.link_point), o.depth, 1e-12);
      } else {
        EXPECT_LT((X.R * o.link_normal).dot(o.object_point - X * o.link_point), 0) << "behind the surface";
        EXPECT_GE((o.object_point - X * o.link_point).norm(), o.depth - 1e-12);  // the hull can cap the depth
      }
    }
    EXPECT_EQ(deepest, p.depth > floor ? p.depth : 0.0) << k;
  }
  EXPECT_GE(deep_cases, 3);  // the poses did overlap
  EXPECT_THROW(depth.overlaps(Pose::identity(), h.model.mid(), 0), InputError);
}

TEST(SurfaceDepth, AThinObjectInsideALinkIsSeenFromTheObjectSide) {
  auto h = load_hand("", "parametric");
  FkWorkspace ws(h.model);
  const Eigen::VectorXd q = h.model.mid();
  // A 2 mm cube at the centre of the root link's hull: no hand surface point is inside it, only the object side
  // sees it, and its depth is the hull's (closed form for a box-like hull) minus at most the cube's half-diagonal.
  int link = -1;
  ConvexHull hull;
  for (size_t li = 0; li < h.model.links.size() && link < 0; ++li) {
    const TriMesh& m = h.model.links[li].geometry();
    if (m.empty()) continue;
    hull = convex_hull(m.vertices);
    if (hull.solid() && -hull.signed_distance(hull.centre) > 0.004) link = int(li);
  }
  ASSERT_GE(link, 0) << "no link with a thick hull";
  forward_kinematics(h.model, Pose::identity(), q, ws);
  const Vector3d c = ws.link[size_t(link)] * hull.centre;
  const Vector3d half = Vector3d::Constant(0.001);
  TriMesh tiny = make_box(2 * half);
  for (auto& v : tiny.vertices) v += c;
  SurfaceDepth thin(h.model, tiny, [&](const Vector3d& p) { return box_sdf(half, p - c); });
  Penetration p = thin.measure(Pose::identity(), q);
  EXPECT_TRUE(p.object_side);
  auto found = thin.overlaps(Pose::identity(), q, 0.001);
  ASSERT_FALSE(found.empty());
  for (const Overlap& o : found) EXPECT_TRUE(o.object_side && o.link == link);
  const double expect = -hull.signed_distance(hull.centre);
  EXPECT_LE(p.depth, expect + half.norm() + 1e-12);
  EXPECT_GE(p.depth, expect - half.norm() - 1e-12);
  // Far away: nothing.
  Pose away;
  away.t = Vector3d(1, 0, 0);
  EXPECT_EQ(thin.measure(away, q).depth, 0);
  EXPECT_EQ(thin.measure(away, q).link, -1);
  EXPECT_THROW(SurfaceDepth(h.model, TriMesh{}, [](const Vector3d&) { return 1.0; }), InputError);
}

// A one-link "hand" whose collision mesh is a U: a 6 x 6 x 1 cm slab with two 1 cm walls 3 cm high.
HandModel u_hand() {
  HandModel m;
  m.name = "u";
  Link l;
  l.name = "base";
  l.collision.append(make_box(Vector3d(0.06, 0.06, 0.01)));
  for (double x : {-0.025, 0.025}) {
    Pose T;
    T.t = Vector3d(x, 0, 0.02);
    l.collision.append(make_box(Vector3d(0.01, 0.06, 0.03)), T);
  }
  m.links.push_back(l);
  return m;
}

TEST(SurfaceDepth, AnObjectInTheHollowOfAConcaveLinkIsClearAndOneSunkIntoItsFloorIsNot) {
  HandModel m = u_hand();
  const Vector3d half(0.01, 0.01, 0.01);
  auto depth_of_cube_at = [&](const Vector3d& c) {
    TriMesh cube = make_box(2 * half);
    for (auto& v : cube.vertices) v += c;
    SurfaceDepth d(m, cube, [&](const Vector3d& p) { return box_sdf(half, p - c); });
    return d.measure(Pose::identity(), Eigen::VectorXd(0));
  };
  // In the hollow, 2 mm above the floor (top at z = 5 mm): inside the link's convex hull, outside the link.
  const ConvexHull hull = convex_hull(m.links[0].collision.vertices);
  ASSERT_LT(hull.signed_distance(Vector3d(0, 0, 0.017)), -0.01);
  EXPECT_EQ(depth_of_cube_at(Vector3d(0, 0, 0.017)).depth, 0);
  // Sunk 3 mm into the floor: the object side reads it (the cube's bottom face is inside the slab).
  Penetration p = depth_of_cube_at(Vector3d(0, 0, 0.012));
  EXPECT_NEAR(p.depth, 0.003, 1e-3 + 1e-9);
  EXPECT_EQ(p.link, 0);
}

}  // namespace
}  // namespace funco
