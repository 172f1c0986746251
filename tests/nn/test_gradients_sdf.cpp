// sdf_lookup: values against closed forms (an affine field is reproduced exactly by trilinear interpolation,
// outside the box the distance to the box is added), per-batch grids, and gradients through the harness.
#include <cmath>

#include <gtest/gtest.h>

#include "models/nn/ops_sdf.hpp"
#include "tests/support/gradcheck.hpp"

using namespace funco::nn;
using funco::nn::test::gradcheck;

namespace {

struct TestGrid {
  std::vector<float> v;
  SdfView view;
};

// values f(x) = a·x + d on an n^3 grid at `origin` with spacing h.
TestGrid affine_grid(std::array<float, 3> a, float d, int n, std::array<float, 3> origin, float h) {
  TestGrid g;
  g.v.resize(size_t(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        float x = origin[0] + h * i, y = origin[1] + h * j, z = origin[2] + h * k;
        g.v[i + size_t(n) * (j + size_t(n) * k)] = a[0] * x + a[1] * y + a[2] * z + d;
      }
  g.view = {g.v.data(), {n, n, n}, origin, h};
  return g;
}

// A non-affine field (a sphere's distance) for gradient checks: the interpolant has curvature across cells.
TestGrid sphere_grid(int n, float h, float r) {
  TestGrid g;
  g.v.resize(size_t(n) * n * n);
  const float o = -h * (n - 1) / 2;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        float x = o + h * i, y = o + h * j, z = o + h * k;
        g.v[i + size_t(n) * (j + size_t(n) * k)] = std::sqrt(x * x + y * y + z * z) - r;
      }
  g.view = {g.v.data(), {n, n, n}, {o, o, o}, h};
  return g;
}

}  // namespace

TEST(SdfLookup, ReproducesAnAffineFieldAndAddsTheBoxDistanceOutside) {
  TestGrid g = affine_grid({0.3f, -0.7f, 1.1f}, 0.2f, 5, {-1.f, -1.f, -1.f}, 0.5f);
  Tensor p = Tensor::from({1, 3, 3}, {0.13f, -0.42f, 0.77f,   // inside
                                      1.5f, 0.2f, -0.3f,      // x beyond the box (upper x = 1)
                                      -2.f, 3.f, 0.1f});      // x and y beyond
  Tensor v = sdf_lookup(Var(p), {g.view}).value();
  auto f = [](float x, float y, float z) { return 0.3f * x - 0.7f * y + 1.1f * z + 0.2f; };
  EXPECT_NEAR(v.at({0, 0}), f(0.13f, -0.42f, 0.77f), 1e-5);
  EXPECT_NEAR(v.at({0, 1}), f(1.f, 0.2f, -0.3f) + 0.5f, 1e-5);
  EXPECT_NEAR(v.at({0, 2}), f(-1.f, 1.f, 0.1f) + std::sqrt(1.f + 4.f), 1e-5);
}

TEST(SdfLookup, EachBatchEntryUsesItsOwnGrid) {
  TestGrid a = affine_grid({1, 0, 0}, 0, 4, {-1, -1, -1}, 1.f);
  TestGrid b = affine_grid({0, 0, 2}, 1, 4, {-1, -1, -1}, 1.f);
  Tensor p = Tensor::from({2, 1, 3}, {0.25f, 0.5f, 0.75f, 0.25f, 0.5f, 0.75f});
  Tensor v = sdf_lookup(Var(p), {a.view, b.view}).value();
  EXPECT_NEAR(v.at({0, 0}), 0.25f, 1e-6);
  EXPECT_NEAR(v.at({1, 0}), 2.5f, 1e-6);
  EXPECT_THROW(sdf_lookup(Var(p), {a.view, b.view, a.view}), std::invalid_argument);
  EXPECT_THROW(sdf_lookup(Var(Tensor({2, 4})), {a.view}), std::invalid_argument);
  SdfView bad = a.view;
  bad.voxel = 0;
  EXPECT_THROW(sdf_lookup(Var(p), {bad}), std::invalid_argument);
}

TEST(SdfLookup, GradientMatchesFiniteDifferencesInsideAndOutside) {
  TestGrid a = sphere_grid(9, 0.25f, 0.6f), b = sphere_grid(9, 0.25f, 0.3f);
  // Points at cell fractions in [0.25, 0.75] so the ±1e-2 steps stay inside one cell (the interpolant is C0
  // across faces); the last ones lie outside the box (half-width 1).
  std::vector<float> pts;
  for (int i = 0; i < 6; ++i)
    for (int c = 0; c < 3; ++c) pts.push_back(-0.9f + 0.25f * float((i * 3 + c * 5) % 7) + 0.06f + 0.02f * float((i + c) % 4));
  const float outside[] = {1.43f, 0.31f, -0.46f, -0.62f, 1.7f, 1.29f};
  pts.insert(pts.end(), outside, outside + 6);
  const int n = int(pts.size() / 3);
  std::vector<float> two(pts);
  two.insert(two.end(), pts.begin(), pts.end());
  Tensor p = Tensor::from({2, n, 3}, two);
  EXPECT_TRUE(gradcheck("sdf_lookup", [&](const std::vector<Var>& x) { return sdf_lookup(x[0], {a.view, b.view}); }, {p}));
}
