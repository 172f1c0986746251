// Mass properties against closed forms, repair of damaged primitives, mesh file I/O errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "datasets/object/split.hpp"
#include "models/object/exact.hpp"
#include "models/object/mass.hpp"
#include "models/mesh/mesh.hpp"
#include "models/object/repair.hpp"
#include "models/object/sdf.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "tests/support/support.hpp"

using namespace funco;
using namespace funco::object;

static TriMesh translated(TriMesh m, const Eigen::Vector3d& t) {
  for (auto& v : m.vertices) v += t;
  return m;
}

TEST(MassProperties, BoxClosedFormWithOffset) {
  const Eigen::Vector3d size(0.1, 0.2, 0.3), t(0.05, -0.02, 0.4);
  auto mp = compute_mass_properties(translated(make_box(size), t), 500);
  const double V = size.prod(), m = 500 * V;
  EXPECT_NEAR(mp.volume, V, 1e-15);
  EXPECT_NEAR(mp.mass, m, 1e-12);
  EXPECT_LT((mp.com - t).norm(), 1e-12);
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
  I(0, 0) = m / 12 * (size.y() * size.y() + size.z() * size.z());
  I(1, 1) = m / 12 * (size.x() * size.x() + size.z() * size.z());
  I(2, 2) = m / 12 * (size.x() * size.x() + size.y() * size.y());
  EXPECT_LT((mp.inertia - I).norm(), 1e-12 * I.norm() + 1e-15);
}

TEST(MassProperties, CylinderPolyhedronExactVolumeAndNearInertia) {
  const double r = 0.04, h = 0.12;
  const int n = 128;
  auto mp = compute_mass_properties(make_cylinder(r, h, n), 1000);
  const double V = 0.5 * n * r * r * std::sin(2 * M_PI / n) * h;  // prism over the inscribed polygon
  EXPECT_NEAR(mp.volume, V, 1e-14);
  const double m = 1000 * M_PI * r * r * h;  // smooth cylinder, for the inertia comparison
  EXPECT_NEAR(mp.inertia(2, 2), 0.5 * m * r * r, 2e-3 * 0.5 * m * r * r);
  EXPECT_NEAR(mp.inertia(0, 0), m / 12 * (3 * r * r + h * h), 2e-3 * m / 12 * (3 * r * r + h * h));
  EXPECT_NEAR(mp.inertia(0, 1), 0, 1e-12);
}

TEST(MassProperties, SphereAndGridIntegrationAgree) {
  const double r = 0.05;
  TriMesh s = make_sphere(r, 4);
  auto mp = compute_mass_properties(s, 500);
  const double V = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(mp.volume, V, 3e-3 * V);
  EXPECT_NEAR(mp.inertia(1, 1), 0.4 * 500 * V * r * r, 6e-3 * 0.4 * 500 * V * r * r);
  // Second algorithm: midpoint integration of the SDF's inside set.
  ExactSdf exact(s, InsideMethod::kRay);
  SdfOptions opt;
  opt.resolution = 48;
  auto grid = build_sdf(s, exact, opt);
  auto g = mass_properties_from_sdf(grid, 500, 2);
  EXPECT_NEAR(g.volume, mp.volume, 0.01 * mp.volume);
  EXPECT_LT(g.com.norm(), 1e-3 * r);
  EXPECT_NEAR(g.inertia(0, 0), mp.inertia(0, 0), 0.02 * mp.inertia(0, 0));
}

TEST(Repair, ClosedPrimitiveIsUntouched) {
  auto r = repair_mesh(make_sphere(0.03, 2));
  EXPECT_FALSE(r.report.repaired());
  EXPECT_TRUE(r.report.closed && r.report.bounds_volume);
  EXPECT_EQ(r.report.inside, InsideMethod::kRay);
}

TEST(Repair, FillsHoleAndRestoresVolume) {
  TriMesh box = make_box({0.1, 0.1, 0.1});
  box.triangles.erase(box.triangles.begin(), box.triangles.begin() + 2);  // open the -z face
  auto r = repair_mesh(box);
  EXPECT_FALSE(r.report.closed_before);
  EXPECT_EQ(r.report.holes_filled, 1u);
  EXPECT_TRUE(r.report.closed);
  EXPECT_EQ(r.report.inside, InsideMethod::kRay);
  EXPECT_NEAR(compute_mass_properties(r.mesh).volume, 1e-3, 1e-15);
}

TEST(Repair, FlipsInwardMeshAndDropsFlatSliver) {
  TriMesh box = make_box({0.1, 0.2, 0.1});
  for (auto& t : box.triangles) std::swap(t[1], t[2]);
  // A triangle and its reverse twin: closed, zero volume (as in several YCB meshes).
  int b = int(box.vertices.size());
  box.vertices.push_back({1, 1, 1}), box.vertices.push_back({1.01, 1, 1}), box.vertices.push_back({1, 1.01, 1});
  box.triangles.push_back({b, b + 1, b + 2});
  box.triangles.push_back({b, b + 2, b + 1});
  auto r = repair_mesh(box);
  EXPECT_TRUE(r.report.repaired());
  EXPECT_EQ(r.report.components, 1u);
  EXPECT_EQ(r.report.inside, InsideMethod::kRay);
  EXPECT_NEAR(compute_mass_properties(r.mesh).volume, 0.002, 1e-15);
}

TEST(Repair, OverlappingComponentsUseWindingNumbersAndUnion) {
  TriMesh a = make_box({0.1, 0.1, 0.1});
  TriMesh b = translated(make_box({0.1, 0.1, 0.1}), {0.05, 0, 0});
  int off = int(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (auto t : b.triangles) a.triangles.push_back({t[0] + off, t[1] + off, t[2] + off});
  auto r = repair_mesh(a);
  EXPECT_EQ(r.report.inside, InsideMethod::kWinding);
  ExactSdf exact(r.mesh, r.report.inside);
  EXPECT_TRUE(exact.inside({0.02, 0, 0}));   // inside both
  EXPECT_TRUE(exact.inside({-0.04, 0, 0}));  // inside one only
  EXPECT_FALSE(exact.inside({0.2, 0, 0}));
  SdfOptions opt;
  opt.resolution = 40;
  auto mp = mass_properties_from_sdf(build_sdf(r.mesh, exact, opt));
  EXPECT_NEAR(mp.volume, 0.15 * 0.1 * 0.1, 0.02 * 0.0015);  // the union, not the sum 0.002
  EXPECT_NEAR(mp.com.x(), 0.025, 1e-3);
}

// Heap histories for the hole-filling tests: history k > 0 leaves 64 free chunks of one size (256 B to 64 KB, the
// range of the hole filler's triangulation blocks) between live guards, freed forward, backward or every other
// one, so that the blocks of a later allocation land in another address order. The guards live with the result.
static constexpr int kHeapHistories = 36;
static std::vector<std::unique_ptr<char[]>> heap_history(int k) {
  std::vector<std::unique_ptr<char[]>> guards, chunks;
  if (k == 0) return guards;
  const size_t size = size_t(256) << ((k - 1) % 9);
  const int order = (k - 1) / 9;
  for (int i = 0; i < 64; ++i) chunks.emplace_back(new char[size]), guards.emplace_back(new char[24]);
  if (order >= 2)
    for (size_t i = size_t(order - 2); i < chunks.size(); i += 2) chunks[i].reset();
  if (order % 2) std::reverse(chunks.begin(), chunks.end());
  chunks.clear();
  return guards;
}

static uint64_t mesh_hash(const TriMesh& m) {
  const uint64_t h = hash64(m.vertices.data(), m.vertices.size() * sizeof(m.vertices[0]));
  return hash64(m.triangles.data(), m.triangles.size() * sizeof(m.triangles[0]), h);
}

// Repairs `m` after each heap history and expects one result: the same bytes every time.
static void expect_repair_independent_of_heap(const TriMesh& m, const std::string& what) {
  const uint64_t first = mesh_hash(repair_mesh(m).mesh);
  int differ = 0;
  for (int k = 1; k <= kHeapHistories; ++k) {
    auto guards = heap_history(k);
    differ += mesh_hash(repair_mesh(m).mesh) != first;
  }
  EXPECT_EQ(differ, 0) << what << ": another mesh after " << differ << " of " << kHeapHistories << " heap histories";
}

// An open tube (float coordinates, as in STL) whose rim is mirror-symmetric in y, tilted and slightly raised:
// triangulate_hole then meets exactly equal patch weights, and its pick among them followed the heap addresses of
// its Delaunay cells (before the fix, in a scratch process, 23 and 25 of the 36 histories gave another cap).
static TriMesh open_tube(int n, double (*rim_z)(int k, double x, double y)) {
  const double r = 0.02;
  TriMesh m;
  m.vertices.resize(size_t(2 * n + 1), Eigen::Vector3d::Zero());  // bottom ring, top ring, bottom centre
  for (int k = 0; k < n / 2; ++k) {
    const double a = 2 * M_PI * (k + 0.5) / n, x = r * std::cos(a), y = r * std::sin(a);
    const float fx = float(x), fy = float(y), fz = float(0.1 + rim_z(k, x, y / r));
    m.vertices[size_t(k)] = {fx, fy, 0}, m.vertices[size_t(n - 1 - k)] = {fx, -fy, 0};
    m.vertices[size_t(n + k)] = {fx, fy, fz}, m.vertices[size_t(2 * n - 1 - k)] = {fx, -fy, fz};
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.triangles.push_back({i, j, n + j}), m.triangles.push_back({i, n + j, n + i}), m.triangles.push_back({2 * n, j, i});
  }
  return m;
}

TEST(Repair, HoleFillingDoesNotDependOnTheHeapHistory) {
  // A tilted roof ridge along x (16 sides) and a tilted crown of alternating heights (40 sides).
  const TriMesh ridge = open_tube(16, [](int, double x, double y) { return 0.05 * x + 0.001 * std::abs(y); });
  const TriMesh crown = open_tube(40, [](int k, double x, double) { return 0.05 * x + 0.001 * (k % 2); });
  for (const TriMesh* m : {&ridge, &crown}) {
    auto r = repair_mesh(*m);
    ASSERT_EQ(r.report.holes_filled, 1u);
    EXPECT_TRUE(r.report.closed);
  }
  expect_repair_independent_of_heap(ridge, "ridge");
  expect_repair_independent_of_heap(crown, "crown");
}

// The real case: contactdb+toothpaste built another mesh (and object cache file) after another object.
TEST(Repair, ToothpasteIsTheSameAloneAndAfterOtherObjects) {
  FUNCO_REQUIRE_DATA();
  const TriMesh tooth = load_mesh(mesh_path(test::data_dir(), "contactdb+toothpaste"));
  const uint64_t alone = mesh_hash(repair_mesh(tooth).mesh);
  repair_mesh(load_mesh(mesh_path(test::data_dir(), "contactdb+stapler")));
  EXPECT_EQ(mesh_hash(repair_mesh(tooth).mesh), alone) << "after contactdb+stapler";
  expect_repair_independent_of_heap(tooth, "contactdb+toothpaste");
}

TEST(MeshIo, StlRoundTripWeldsVertices) {
  auto dir = make_temp_dir("mesh_io");
  TriMesh c = make_cylinder(0.02, 0.05, 16);
  save_stl(dir / "c.stl", c);
  TriMesh back = load_mesh(dir / "c.stl");
  EXPECT_EQ(back.num_triangles(), c.num_triangles());
  EXPECT_EQ(back.num_vertices(), c.num_vertices());
  EXPECT_NEAR(compute_mass_properties(back).volume, compute_mass_properties(c).volume, 1e-12);
}

// The hands' import (assimp's join, a scale per axis) describes the same surface as the objects' welded one;
// a mirroring scale keeps the triangles outward (positive signed volume).
TEST(MeshIo, JoinAndScaleKeepTheSurface) {
  auto dir = make_temp_dir("mesh_join");
  TriMesh b = make_box({0.04, 0.02, 0.01});
  save_stl(dir / "b.stl", b);
  TriMesh joined = load_mesh(dir / "b.stl", {.weld_positions = false});
  ASSERT_EQ(joined.num_triangles(), b.num_triangles());
  for (size_t t = 0; t < b.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) EXPECT_LT((joined.corner(t, k) - b.corner(t, k)).norm(), 1e-8);  // assimp keeps floats
  const Eigen::Vector3d scale(2, -1, 0.5);
  for (bool weld : {true, false}) {
    TriMesh m = load_mesh(dir / "b.stl", {.scale = scale, .weld_positions = weld});
    EXPECT_NEAR(compute_mass_properties(m).volume, 0.04 * 0.02 * 0.01, 1e-11) << "weld " << weld;
    EXPECT_NEAR(m.bbox().sizes().x(), 0.08, 1e-8);
  }
}

TEST(MeshIo, BadFilesNameTheFile) {
  auto dir = make_temp_dir("mesh_bad");
  try {
    load_mesh(dir / "missing.stl");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.stl"), std::string::npos);
  }
  write_file_atomic(dir / "junk.stl", "this is not a mesh at all");
  try {
    load_mesh(dir / "junk.stl");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("junk.stl"), std::string::npos);
  }
}
