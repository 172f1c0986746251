// The objects stage on a procedural data folder (split + STL meshes): caching, incremental rebuild,
// corrupt cache recovery, missing meshes; and the loader on a few real objects when the data is present.
#include <gtest/gtest.h>

#include "datasets/object/split.hpp"
#include "models/object/exact.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/objects.hpp"
#include "tests/support/support.hpp"

namespace fs = std::filesystem;
using namespace funco;
using namespace funco::object;

static fs::path make_data_folder(const std::string& tag) {
  fs::path d = make_temp_dir(tag);
  fs::create_directories(d / "CMapDataset_filtered");
  write_file_atomic(d / "CMapDataset_filtered" / "split_train_validate_objects.json",
                    R"({"train": ["prim+box", "prim+ball", "prim+gone"], "validate": ["prim+can"]})");
  auto put = [&](const std::string& n, const TriMesh& m) {
    fs::create_directories(d / "data_urdf/object/prim" / n);
    save_stl(d / "data_urdf/object/prim" / n / (n + ".stl"), m);
  };
  put("box", make_box({0.08, 0.05, 0.03}));
  put("ball", make_sphere(0.04, 3));
  put("can", make_cylinder(0.03, 0.1, 32));
  return d;
}

static stages::ObjectsOptions small_options() {
  stages::ObjectsOptions o;
  o.build.sdf.resolution = 24;
  o.build.samples = 4096;
  o.build.check_points = 500;
  o.jobs = 2;
  return o;
}

TEST(Split, ReadsEntriesAndFlagsMissingMeshes) {
  fs::path d = make_data_folder("split");
  auto e = read_split(d);
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].name, "prim+box");
  EXPECT_EQ(e[0].split, "train");
  EXPECT_EQ(e[3].split, "validate");
  EXPECT_TRUE(e[0].present);
  EXPECT_FALSE(e[2].present);
  write_file_atomic(split_file(d), R"({"train": ["nodataset"], "validate": []})");
  EXPECT_THROW(read_split(d), InputError);
  write_file_atomic(split_file(d), R"({"train": [)");
  try {
    read_split(d);
    FAIL();
  } catch (const InputError& ex) {
    EXPECT_NE(std::string(ex.what()).find("split_train_validate_objects.json"), std::string::npos);
  }
}

TEST(ObjectsStage, CachesIncrementallyAndRecoversFromCorruption) {
  fs::path d = make_data_folder("stage");
  fs::path cache = make_temp_dir("stage_cache");
  auto opt = small_options();
  auto r1 = stages::run_objects_stage(cache, read_split(d), opt);
  ASSERT_EQ(r1.size(), 4u);
  EXPECT_EQ(r1[0].status, "ok");
  EXPECT_TRUE(r1[0].rebuilt);
  EXPECT_EQ(r1[2].status, "missing");
  EXPECT_NEAR(r1[0].summary["volume"].get<double>(), 0.08 * 0.05 * 0.03, 1e-6 * 0.08 * 0.05 * 0.03);  // STL stores floats
  EXPECT_NEAR(r1[0].summary["mass"].get<double>(), 500 * 0.08 * 0.05 * 0.03, 1e-6 * 500 * 0.08 * 0.05 * 0.03);
  EXPECT_LE(r1[1].summary["max_sdf_error"].get<double>(), r1[1].summary["sdf_check"]["half_diagonal"].get<double>());
  EXPECT_EQ(r1[1].summary["sdf_check"]["sign_errors"].get<size_t>(), 0u);

  // Rerun: nothing rebuilt.
  auto r2 = stages::run_objects_stage(cache, read_split(d), opt);
  for (const auto& r : r2) EXPECT_FALSE(r.rebuilt) << r.entry.name;

  // Change one mesh: only it is rebuilt.
  save_stl(d / "data_urdf/object/prim/ball/ball.stl", make_sphere(0.05, 3));
  // Corrupt another object's cache file: detected and rebuilt.
  fs::path blob = cache / "objects" / "prim+can.bin";
  std::string bytes = read_file(blob);
  bytes[bytes.size() / 2] ^= 0x20;
  write_file_atomic(blob, bytes);
  auto r3 = stages::run_objects_stage(cache, read_split(d), opt);
  EXPECT_FALSE(r3[0].rebuilt);
  EXPECT_TRUE(r3[1].rebuilt);
  EXPECT_TRUE(r3[3].rebuilt);
  EXPECT_GT(r3[1].summary["volume"].get<double>(), r1[1].summary["volume"].get<double>());

  // A different resolution is a different key.
  opt.build.sdf.resolution = 20;
  auto r4 = stages::run_objects_stage(cache, read_split(d), opt);
  EXPECT_TRUE(r4[0].rebuilt);
  EXPECT_EQ(r4[0].summary["sdf_resolution"].get<int>(), 20);
}

TEST(ObjectsStage, LoaderReturnsTheFullModel) {
  fs::path d = make_data_folder("loader");
  fs::path cache = make_temp_dir("loader_cache");
  auto o = small_options().build;
  ObjectModel m = stages::load_object(cache, d, "prim+can", o);
  ObjectModel again = stages::load_object(cache, d, "prim+can", o);  // from the cache
  EXPECT_EQ(m.samples.size(), 4096u);
  EXPECT_EQ(again.samples.points, m.samples.points);
  EXPECT_EQ(again.sdf.values(), m.sdf.values());
  EXPECT_EQ(again.mesh.num_triangles(), m.mesh.num_triangles());
  EXPECT_EQ(again.mass.inertia, m.mass.inertia);
  EXPECT_NEAR(m.scale, std::hypot(0.03, 0.05), 1e-3);  // farthest surface point: the rim
  EXPECT_LT(m.sdf.sdf({0, 0, 0}), -0.025);
  EXPECT_THROW(stages::load_object(cache, d, "prim+gone", o), InputError);
  EXPECT_THROW(stages::load_object(cache, d, "nonsense", o), InputError);
}

// Real data: a few objects covering the three kinds (closed, hole-filled, overlapping components).
TEST(ObjectsRealData, RepresentativeObjects) {
  FUNCO_REQUIRE_DATA();
  fs::path cache = make_temp_dir("real_cache");
  ObjectBuildOptions o;
  o.sdf.resolution = 48;
  o.samples = 8192;
  o.check_points = 1000;
  std::vector<ObjectEntry> entries;
  for (const auto& e : read_split(test::data_dir()))
    if (e.name == "ycb+lemon" || e.name == "contactdb+flashlight" || e.name == "ycb+tomato_soup_can" ||
        e.name == "contactdb+stanford_bunny")
      entries.push_back(e);
  ASSERT_EQ(entries.size(), 4u);
  stages::ObjectsOptions so;
  so.build = o;
  auto res = stages::run_objects_stage(cache, entries, so);
  std::map<std::string, stages::ObjectResult> by;
  for (auto& r : res) by[r.entry.name] = r;
  EXPECT_EQ(by["contactdb+stanford_bunny"].status, "missing");
  EXPECT_EQ(by["ycb+lemon"].status, "ok");
  EXPECT_EQ(by["ycb+tomato_soup_can"].status, "repaired");
  EXPECT_EQ(by["contactdb+flashlight"].status, "repaired");
  for (const char* n : {"ycb+lemon", "contactdb+flashlight", "ycb+tomato_soup_can"}) {
    const auto& s = by[n].summary;
    EXPECT_LE(s["max_sdf_error"].get<double>(), s["sdf_check"]["half_diagonal"].get<double>()) << n;
    EXPECT_EQ(s["sdf_check"]["sign_errors"].get<size_t>(), 0u) << n;
    EXPECT_GT(s["volume"].get<double>(), 0) << n;
  }
  // Lemon: about 97 cm^3 (closed scan), scale a few centimetres.
  EXPECT_NEAR(by["ycb+lemon"].summary["volume"].get<double>(), 9.68e-5, 1e-6);
  EXPECT_GT(by["ycb+lemon"].summary["scale"].get<double>(), 0.02);
  EXPECT_LT(by["ycb+lemon"].summary["scale"].get<double>(), 0.08);
  // Flashlight (open, overlapping parts): the grid-integrated volume is near the divergence estimate
  // of the hole-filled surface (5.6e-5 m^3).
  EXPECT_NEAR(by["contactdb+flashlight"].summary["volume"].get<double>(), 5.64e-5, 0.05 * 5.64e-5);
}

// A cache that cannot be written (here the cache root is a file: as a full disk, not the user's input) is an
// internal error of that object, told apart from a bad mesh, so `funco objects` exits 1 for it, not 2.
TEST(ObjectsStage, AnUnwritableCacheIsAnInternalErrorNotBadInput) {
  fs::path d = make_data_folder("unwritable");
  const fs::path root = make_temp_dir("unwritable_cache") / "file";
  write_file_atomic(root, "not a folder");
  auto r = stages::run_objects_stage(root, read_split(d), small_options());
  ASSERT_EQ(r[0].status, "error");
  EXPECT_TRUE(r[0].internal_error) << r[0].error;
  EXPECT_EQ(r[2].status, "missing");
  EXPECT_FALSE(r[2].internal_error);
}

// An object's cache file is the same bytes for every build at any --jobs: it held the build's wall time, so
// identical runs never wrote identical files.
TEST(ObjectsStage, ACacheFileIsTheSameBytesEveryBuildAtAnyJobs) {
  const fs::path d = make_data_folder("same_bytes");
  stages::ObjectsOptions o = small_options();
  auto build = [&](const std::string& tag, int jobs) {
    const fs::path cache = make_temp_dir(tag);
    o.jobs = jobs;
    stages::run_objects_stage(cache, read_split(d), o);
    return cache / "objects";
  };
  const fs::path one = build("same_bytes_1", 1), again = build("same_bytes_1b", 1), two = build("same_bytes_2", 2);
  for (const char* name : {"prim+box.bin", "prim+ball.bin", "prim+can.bin"}) {
    const std::string bytes = read_file(one / name);
    EXPECT_TRUE(read_file(again / name) == bytes) << name << ": a second build differs";
    EXPECT_TRUE(read_file(two / name) == bytes) << name << ": the build on 2 threads differs";
  }
}

// An object mesh far beyond the data's sizes is refused naming its file before the repair and the SDF: a vertex 5 m
// from the origin (the SDF box would span it), a file over 1 GiB (not even read: a sparse file here), and more than
// two million triangles.
TEST(ObjectsStage, AnAbsurdMeshIsRefusedNamingItsFileBeforeTheSdf) {
  fs::path d = make_temp_dir("absurd_meshes");
  fs::create_directories(d / "CMapDataset_filtered");
  write_file_atomic(d / "CMapDataset_filtered" / "split_train_validate_objects.json",
                    R"({"train": ["prim+far", "prim+huge"], "validate": []})");
  for (const char* n : {"far", "huge"}) fs::create_directories(d / "data_urdf/object/prim" / n);
  TriMesh far = make_box({0.05, 0.05, 0.05});
  for (auto& v : far.vertices) v.x() += 5;
  save_stl(d / "data_urdf/object/prim/far/far.stl", far);
  const fs::path huge = d / "data_urdf/object/prim/huge/huge.stl";
  write_file_atomic(huge, "solid x\n");
  fs::resize_file(huge, kMaxObjectFileBytes + 1);
  auto r = stages::run_objects_stage(make_temp_dir("absurd_cache"), read_split(d), small_options());
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].status, "error");
  EXPECT_THAT(r[0].error, ::testing::HasSubstr("far.stl: vertices up to 5.025 m from the object frame's origin"));
  EXPECT_THAT(r[0].error, ::testing::HasSubstr("beyond 2 m"));
  EXPECT_EQ(r[1].status, "error");
  EXPECT_THAT(r[1].error, ::testing::HasSubstr("huge.stl: 1073741825 bytes, more than an object mesh may have"));
  for (const auto& x : r) EXPECT_FALSE(x.internal_error) << x.error;
  fs::remove(huge);

  TriMesh many;
  many.vertices = {{0, 0, 0}, {0.01, 0, 0}, {0, 0.01, 0}};
  many.triangles.assign(kMaxObjectTriangles + 1, {0, 1, 2});
  funco::test::expect_input_error([&] { check_object_mesh(many, "many.stl"); },
                                  {"many.stl: 2000001 triangles, more than an object may have (2000000)"});
  many.triangles.resize(kMaxObjectTriangles);
  EXPECT_NO_THROW(check_object_mesh(many, "many.stl"));
}
