// Analytic contact shapes: values at hand-computed points, gradients against finite differences and
// continuity, mass properties against closed forms (Steiner's formula for the rounded box), the grid adapter.
#include <gtest/gtest.h>

#include <random>

#include <Eigen/Geometry>

#include "eval/contact_shape.hpp"
#include "models/object/object_model.hpp"
#include "pipeline/core/error.hpp"

namespace funco::eval {
namespace {

using Eigen::Vector3d;

void expect_gradient_matches_fd(const ContactShape& s, const Vector3d& p) {
  Vector3d g;
  s.sdf(p, g);
  const double h = 1e-7;
  for (int k = 0; k < 3; ++k) {
    Vector3d e = Vector3d::Zero();
    e[k] = h;
    double fd = (s.sdf(p + e) - s.sdf(p - e)) / (2 * h);
    EXPECT_NEAR(g[k], fd, 1e-5) << s.name() << " at " << p.transpose() << " component " << k;
  }
  EXPECT_NEAR(g.norm(), 1.0, 1e-12);
}

// Points within `band` of the surface (both sides), where the gradient must be smooth.
std::vector<Vector3d> near_surface(const ContactShape& s, double band, int n) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vector3d> out;
  double r = s.bounding_radius() * 1.1;
  while (int(out.size()) < n) {
    Vector3d p(u(rng) * r, u(rng) * r, u(rng) * r);
    if (std::abs(s.sdf(p)) < band) out.push_back(p);
  }
  return out;
}

TEST(Shapes, SphereValuesAndGradient) {
  SphereShape s(0.03);
  EXPECT_NEAR(s.sdf(Vector3d(0.05, 0, 0)), 0.02, 1e-15);
  EXPECT_NEAR(s.sdf(Vector3d::Zero()), -0.03, 1e-15);
  for (auto& p : near_surface(s, 0.01, 50)) expect_gradient_matches_fd(s, p);
}

TEST(Shapes, BoxValuesAndGradient) {
  BoxShape b(Vector3d(0.06, 0.04, 0.02), 0.004);
  EXPECT_NEAR(b.sdf(Vector3d(0.05, 0, 0)), 0.02, 1e-15);      // off the +x face
  EXPECT_NEAR(b.sdf(Vector3d(0, 0, -0.011)), 0.001, 1e-15);   // off the -z face
  EXPECT_NEAR(b.sdf(Vector3d(0, 0, 0)), -0.01, 1e-15);        // centre: half the smallest size
  // Off the corner: distance to the inner box (half sizes - r) minus r.
  Vector3d c(0.04, 0.03, 0.02), inner(0.026, 0.016, 0.006);
  EXPECT_NEAR(b.sdf(c), (c - inner).norm() - 0.004, 1e-15);
  for (auto& p : near_surface(b, 0.0035, 200)) expect_gradient_matches_fd(b, p);
}

TEST(Shapes, CylinderValuesAndGradient) {
  CylinderShape c(0.03, 0.1, 0.004);
  EXPECT_NEAR(c.sdf(Vector3d(0.04, 0, 0)), 0.01, 1e-15);
  EXPECT_NEAR(c.sdf(Vector3d(0, 0.0, 0.06)), 0.01, 1e-15);
  EXPECT_NEAR(c.sdf(Vector3d(0, 0.02, 0)), -0.01, 1e-15);
  for (auto& p : near_surface(c, 0.0035, 200)) expect_gradient_matches_fd(c, p);
}

TEST(Shapes, GradientIsContinuousWithinTheRoundingBand) {
  // Walk across an edge 2 mm inside the surface: neighbouring gradients differ by O(step), no jumps.
  BoxShape b(Vector3d::Constant(0.06), 0.004);
  Vector3d prev;
  double worst = 0;
  for (int i = 0; i <= 2000; ++i) {
    double a = M_PI / 2 * i / 2000.0;  // around the x-y edge at (0.026, 0.026), radius 0.004 - 0.002
    Vector3d p(0.026 + 0.002 * std::cos(a), 0.026 + 0.002 * std::sin(a), 0.0);
    Vector3d g;
    EXPECT_NEAR(b.sdf(p, g), -0.002, 1e-12);
    if (i) worst = std::max(worst, (g - prev).norm());
    prev = g;
  }
  EXPECT_LT(worst, 2e-3);
}

TEST(Shapes, MassMatchesClosedForms) {
  const double rho = 500;
  SphereShape s(0.03);
  auto exact = s.mass(rho), num = integrate_mass(s, rho, 96);
  EXPECT_NEAR(num.mass / exact.mass, 1, 1e-3);
  EXPECT_NEAR(num.inertia(0, 0) / exact.inertia(0, 0), 1, 3e-3);
  EXPECT_LT(num.com.norm(), 1e-6);

  BoxShape sharp(Vector3d(0.06, 0.04, 0.02), 0.0);
  auto bx = sharp.mass(rho), bn = integrate_mass(sharp, rho, 128);
  EXPECT_NEAR(bx.mass, rho * 0.06 * 0.04 * 0.02, 1e-15);
  EXPECT_NEAR(bn.mass / bx.mass, 1, 2e-3);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(bn.inertia(k, k) / bx.inertia(k, k), 1, 5e-3) << k;

  // Rounded box volume by Steiner's formula: V + S r + M r^2 + 4/3 pi r^3 of the inner box.
  const double r = 0.004;
  BoxShape rounded(Vector3d(0.06, 0.04, 0.02), r);
  double a = 0.03 - r, b = 0.02 - r, c = 0.01 - r;
  double V = 8 * a * b * c + 8 * (a * b + b * c + c * a) * r + 2 * M_PI * (a + b + c) * r * r + 4.0 / 3 * M_PI * r * r * r;
  EXPECT_NEAR(rounded.mass(rho).mass / (rho * V), 1, 2e-3);

  CylinderShape cyl(0.03, 0.1, 0.0);
  auto cx = cyl.mass(rho), cn = integrate_mass(cyl, rho, 128);
  EXPECT_NEAR(cx.mass, rho * M_PI * 0.03 * 0.03 * 0.1, 1e-12);
  EXPECT_NEAR(cn.mass / cx.mass, 1, 2e-3);
  EXPECT_NEAR(cn.inertia(0, 0) / cx.inertia(0, 0), 1, 5e-3);
  EXPECT_NEAR(cn.inertia(2, 2) / cx.inertia(2, 2), 1, 5e-3);
}

TEST(Shapes, TransformedShapeMovesValuesAndMass) {
  auto box = std::make_shared<BoxShape>(Vector3d(0.06, 0.04, 0.02), 0.0);
  Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Vector3d t(0.01, -0.02, 0.03);
  TransformedShape moved(box, R, t);
  Vector3d p(0.03, 0.01, -0.02), g, gi;
  EXPECT_NEAR(moved.sdf(R * p + t, g), box->sdf(p, gi), 1e-15);
  EXPECT_LT((g - R * gi).norm(), 1e-15);
  auto m = moved.mass(500), mi = box->mass(500);
  EXPECT_LT((m.com - t).norm(), 1e-15);
  EXPECT_LT((m.inertia - R * mi.inertia * R.transpose()).norm(), 1e-15);
}

TEST(Shapes, DemoShapesAndErrors) {
  for (const char* k : {"box", "sphere", "cylinder"}) EXPECT_GT(make_demo_shape(k)->mass(500).mass, 0) << k;
  EXPECT_THROW(make_demo_shape("torus"), InputError);
  EXPECT_THROW(SphereShape(-1), InputError);
  EXPECT_THROW(BoxShape(Vector3d(0.01, 0.01, 0.01), 0.006), InputError);
}

TEST(Shapes, GridAdapterAgreesWithTheAnalyticBox) {
  object::ObjectBuildOptions opt;
  opt.sdf.resolution = 40;
  opt.samples = 500;
  opt.check_points = 200;
  auto model = std::make_shared<object::ObjectModel>(object::build_object_model("cube", make_box(Vector3d::Constant(0.06)), opt));
  GridShape grid(model);
  BoxShape exact(Vector3d::Constant(0.06), 0.0);
  double voxel = model->sdf.voxel();
  for (Vector3d p : {Vector3d(0.035, 0.001, 0.002), Vector3d(-0.002, 0.028, 0.01), Vector3d(0.0, 0.0, -0.025)}) {
    Vector3d g, ge;
    EXPECT_NEAR(grid.sdf(p, g), exact.sdf(p, ge), voxel) << p.transpose();
    EXPECT_GT(g.dot(ge), 0.9) << p.transpose();
    EXPECT_NEAR(g.norm(), 1, 1e-12);
  }
  EXPECT_NEAR(grid.mass(1000).mass, 1000 * 0.06 * 0.06 * 0.06, 1e-9);
  EXPECT_EQ(grid.name(), "cube");
}

// The contact fast path may only skip points where sdf >= 0: every point with sdf < 0 lies in inside_box,
// and sdf_if_inside, when it evaluates, gives exactly sdf(p, grad). Checked by brute force on random points.
void expect_exact_culling(const ContactShape& s, bool bounded, int n = 20000) {
  Vector3d lo, hi;
  s.inside_box(lo, hi);
  if (bounded) {
    EXPECT_TRUE(lo.allFinite() && hi.allFinite()) << s.name();
  }
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  const double r = s.bounding_radius() * 1.5;
  int inside = 0, skipped = 0;
  for (int i = 0; i < n; ++i) {
    // Half the points near the surface, where culling errors would show.
    Vector3d p(u(rng) * r, u(rng) * r, u(rng) * r);
    if (i % 2) p *= s.bounding_radius() / p.norm() * (0.5 + 0.5 * std::abs(u(rng)));
    Vector3d g, g2;
    double d = s.sdf(p, g), d2 = 7;
    bool in_box = (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
    if (d < 0) {
      ++inside;
      EXPECT_TRUE(in_box) << s.name() << " at " << p.transpose() << ": sdf " << d << " outside the inside box";
    }
    if (!in_box) continue;
    if (!s.sdf_if_inside(p, d2, g2)) {
      ++skipped;
      EXPECT_GE(d, 0) << s.name() << " skipped a point with sdf < 0 at " << p.transpose();
      continue;
    }
    EXPECT_EQ(d2, d);
    EXPECT_EQ(g2, g);
  }
  EXPECT_GT(inside, n / 100) << s.name();  // the test points do reach inside
  (void)skipped;
}

TEST(Shapes, InsideBoxAndFastPathNeverSkipAPenetratingPoint) {
  expect_exact_culling(SphereShape(0.03), true);
  expect_exact_culling(BoxShape(Vector3d(0.06, 0.02, 0.04)), true);
  expect_exact_culling(CylinderShape(0.03, 0.1), true);
  Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  expect_exact_culling(TransformedShape(std::make_shared<BoxShape>(Vector3d(0.06, 0.02, 0.04)), R, Vector3d(0.01, -0.02, 0.03)), true);
  Vector3d lo, hi;
  BoxShape(Vector3d(0.06, 0.02, 0.04)).inside_box(lo, hi);
  EXPECT_EQ(hi, Vector3d(0.03, 0.01, 0.02));
  EXPECT_EQ(lo, -hi);
}

TEST(Shapes, GridFastPathSkipsOnlyCellsWithoutNegativeNodes) {
  object::ObjectBuildOptions opt;
  opt.sdf.resolution = 40;
  opt.samples = 500;
  opt.check_points = 200;
  Eigen::Matrix3d R = Eigen::AngleAxisd(0.5, Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  TriMesh mesh = make_box(Vector3d(0.06, 0.03, 0.02));
  for (auto& v : mesh.vertices) v = R * v;
  auto model = std::make_shared<object::ObjectModel>(object::build_object_model("tilted", mesh, opt));
  GridShape grid(model);
  expect_exact_culling(grid, true, 40000);
  // The inside box is about the mesh's bounding box, at most a voxel larger on each side.
  Vector3d lo, hi, mlo = Vector3d::Constant(INFINITY), mhi = -mlo;
  for (auto& v : mesh.vertices) mlo = mlo.cwiseMin(v), mhi = mhi.cwiseMax(v);
  grid.inside_box(lo, hi);
  const double h = model->sdf.voxel();
  EXPECT_LE((lo - mlo).cwiseAbs().maxCoeff(), 2 * h);
  EXPECT_LE((hi - mhi).cwiseAbs().maxCoeff(), 2 * h);
  // Far outside and deep inside.
  Vector3d g;
  double d = 0;
  EXPECT_FALSE(grid.sdf_if_inside(Vector3d(0.2, 0, 0) + mhi, d, g));
  EXPECT_TRUE(grid.sdf_if_inside(Vector3d::Zero(), d, g));
  EXPECT_LT(d, 0);
}

}  // namespace
}  // namespace funco::eval
