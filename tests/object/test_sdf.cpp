// SDF grid against exact queries and closed forms; gradients against finite differences; smoothness.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "models/object/exact.hpp"
#include "models/mesh/mesh.hpp"
#include "models/object/repair.hpp"
#include "models/object/sdf.hpp"

using namespace funco;
using namespace funco::object;

// Exact SDF of an axis-aligned box centred at the origin.
static double box_sdf(const Eigen::Vector3d& p, const Eigen::Vector3d& half) {
  Eigen::Vector3d q = p.cwiseAbs() - half;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

static Eigen::Vector3d random_in(std::mt19937_64& rng, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  std::uniform_real_distribution<double> u(0, 1);
  return lo + (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
}

TEST(ExactSdf, BoxMatchesClosedFormBothInsideMethods) {
  const Eigen::Vector3d size(0.08, 0.05, 0.12);
  TriMesh box = make_box(size);
  ExactSdf ray(box, InsideMethod::kRay), wind(box, InsideMethod::kWinding);
  std::mt19937_64 rng(1);
  for (int i = 0; i < 500; ++i) {
    Eigen::Vector3d p = random_in(rng, -size, size);
    const double ref = box_sdf(p, size / 2);
    EXPECT_NEAR(ray.signed_distance(p), ref, 1e-12);
    if (std::abs(ref) > 1e-9) {
      EXPECT_NEAR(wind.signed_distance(p), ref, 1e-12);
    }
  }
}

TEST(ExactSdf, WindingNumberOfOpenAndClosedSurfaces) {
  TriMesh s = make_sphere(0.05, 3);
  EXPECT_NEAR(winding_number(s, {0.01, 0.0, 0.02}), 1.0, 1e-9);
  EXPECT_NEAR(winding_number(s, {0.2, 0.1, 0.0}), 0.0, 1e-9);
  TriMesh open = make_box({0.1, 0.1, 0.1});
  open.triangles.erase(open.triangles.begin(), open.triangles.begin() + 2);  // one face missing
  EXPECT_GT(winding_number(open, {0, 0, 0.02}), 0.5);  // the hole subtends < half the sphere
  EXPECT_LT(winding_number(open, {0, 0, 0.2}), 0.5);
}

struct GridCase {
  TriMesh mesh;
  InsideMethod method;
};

static void check_grid_against_exact(const TriMesh& mesh, InsideMethod method, int resolution, int n_points) {
  ExactSdf exact(mesh, method);
  SdfOptions opt;
  opt.resolution = resolution;
  SdfBuildStats st;
  SdfGrid grid = build_sdf(mesh, exact, opt, &st);
  EXPECT_GT(st.inside_tests, 0u);
  EXPECT_LT(st.inside_tests, st.nodes / 4);  // the flood fill avoids most exact inside tests
  const double h = grid.voxel(), half_diag = 0.5 * std::sqrt(3.0) * h;
  std::mt19937_64 rng(7);
  int checked_sign = 0;
  for (int i = 0; i < n_points; ++i) {
    Eigen::Vector3d p = random_in(rng, grid.origin(), grid.upper());
    const double ref = exact.signed_distance(p), v = grid.sdf(p);
    EXPECT_LE(std::abs(v - ref), half_diag + 1e-9) << p.transpose();
    if (std::abs(ref) > 2 * half_diag) {
      ++checked_sign;
      EXPECT_EQ(v < 0, ref < 0) << p.transpose();
    }
  }
  EXPECT_GT(checked_sign, n_points / 4);
}

TEST(SdfGrid, SphereAndBoxWithinHalfVoxelDiagonal) {
  check_grid_against_exact(make_sphere(0.05, 3), InsideMethod::kRay, 32, 3000);
  check_grid_against_exact(make_box({0.1, 0.04, 0.07}), InsideMethod::kRay, 40, 3000);
  check_grid_against_exact(make_cylinder(0.03, 0.1, 32), InsideMethod::kWinding, 24, 1000);
}

TEST(SdfGrid, ExactAtNodesAndLayoutPadsTheObject) {
  TriMesh box = make_box({0.1, 0.06, 0.04});
  ExactSdf exact(box, InsideMethod::kRay);
  SdfOptions opt;
  opt.resolution = 30;
  SdfGrid g = build_sdf(box, exact, opt);
  EXPECT_EQ(*std::max_element(g.dims().begin(), g.dims().end()), 31);
  EXPECT_LT(g.origin().x(), -0.05 - 0.01);  // 10 % padding of the longest extent
  EXPECT_GT(g.upper().z(), 0.02 + 0.01);
  for (int k = 0; k < g.dims()[2]; k += 3)
    for (int j = 0; j < g.dims()[1]; j += 3)
      for (int i = 0; i < g.dims()[0]; i += 3) {
        Eigen::Vector3d p = g.origin() + g.voxel() * Eigen::Vector3d(i, j, k);
        EXPECT_NEAR(g.sdf(p), box_sdf(p, {0.05, 0.03, 0.02}), 1e-6);
      }
}

TEST(SdfGrid, GradientsMatchFiniteDifferencesAndSmoothIsContinuous) {
  TriMesh s = make_sphere(0.05, 3);
  ExactSdf exact(s, InsideMethod::kRay);
  SdfOptions opt;
  opt.resolution = 32;
  SdfGrid g = build_sdf(s, exact, opt);
  std::mt19937_64 rng(3);
  const double h = g.voxel(), eps = 1e-7;
  for (int i = 0; i < 300; ++i) {
    Eigen::Vector3d p = random_in(rng, g.origin() - Eigen::Vector3d::Constant(0.02), g.upper() + Eigen::Vector3d::Constant(0.02));
    Eigen::Vector3d grad;
    const double v = g.sdf_and_grad(p, grad);
    EXPECT_DOUBLE_EQ(v, g.sdf(p));
    for (int a = 0; a < 3; ++a) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e[a] = eps;
      const double fd = (g.sdf(p + e) - g.sdf(p - e)) / (2 * eps);
      EXPECT_NEAR(grad[a], fd, 1e-5) << p.transpose();
    }
  }
  // Across a cell face: the smooth gradient is continuous, the interpolant's gradient jumps.
  double max_jump_smooth = 0, max_jump_exact = 0;
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d p = random_in(rng, g.origin() + Eigen::Vector3d::Constant(2 * h), g.upper() - Eigen::Vector3d::Constant(2 * h));
    p.x() = g.origin().x() + h * std::round((p.x() - g.origin().x()) / h);  // on a cell face x = const
    Eigen::Vector3d a, b, c, d;
    Eigen::Vector3d dx(1e-9, 0, 0);
    g.sdf_and_smooth_grad(p - dx, a), g.sdf_and_smooth_grad(p + dx, b);
    g.sdf_and_grad(p - dx, c), g.sdf_and_grad(p + dx, d);
    max_jump_smooth = std::max(max_jump_smooth, (a - b).norm());
    max_jump_exact = std::max(max_jump_exact, (c - d).norm());
  }
  EXPECT_LT(max_jump_smooth, 1e-6);
  EXPECT_GT(max_jump_exact, 1e-3);
  // Near the surface the smooth gradient is the outward normal.
  for (int i = 0; i < 100; ++i) {
    Eigen::Vector3d n = random_in(rng, -Eigen::Vector3d::Ones(), Eigen::Vector3d::Ones()).normalized();
    Eigen::Vector3d grad;
    g.sdf_and_smooth_grad(0.05 * n, grad);
    EXPECT_GT(grad.normalized().dot(n), 0.99);
    EXPECT_NEAR(grad.norm(), 1.0, 0.1);
  }
}

TEST(SdfGrid, BatchedEqualsSingleAndSerialisationRoundTrips) {
  TriMesh b = make_box({0.05, 0.05, 0.08});
  ExactSdf exact(b, InsideMethod::kRay);
  SdfOptions opt;
  opt.resolution = 20;
  SdfGrid g = build_sdf(b, exact, opt);
  std::mt19937_64 rng(5);
  const size_t n = 64;
  std::vector<double> pts(3 * n), v(n), gr(3 * n), v2(n), gs(3 * n), v3(n);
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3d p = random_in(rng, g.origin() * 1.3, g.upper() * 1.3);
    for (int a = 0; a < 3; ++a) pts[3 * i + size_t(a)] = p[a];
  }
  g.sdf(pts.data(), n, v.data());
  g.sdf_and_grad(pts.data(), n, v2.data(), gr.data());
  g.sdf_and_smooth_grad(pts.data(), n, v3.data(), gs.data());
  BinWriter w;
  g.serialize(w);
  BinReader r(w.bytes(), "test");
  SdfGrid back = SdfGrid::deserialize(r);
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3d p(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]), g1, g2;
    EXPECT_EQ(v[i], g.sdf(p));
    EXPECT_EQ(v2[i], g.sdf_and_grad(p, g1));
    EXPECT_EQ(v3[i], g.sdf_and_smooth_grad(p, g2));
    EXPECT_EQ(gr[3 * i + 1], g1[1]);
    EXPECT_EQ(gs[3 * i + 2], g2[2]);
    EXPECT_EQ(back.sdf(p), v[i]);
  }
  std::string bytes = w.bytes();
  BinReader truncated(std::string_view(bytes).substr(0, bytes.size() - 4), "test");
  EXPECT_THROW(SdfGrid::deserialize(truncated), CorruptCache);
}
