// Grasp records: Euler conventions, CSV / JSONL / binary set / cmap_dataset.pt formats and their validation.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>

#include "tests/support/support.hpp"

#include <cmath>
#include <random>

#include "datasets/grasps/cmap.hpp"
#include "datasets/grasps/grasp_set.hpp"
#include "datasets/grasps/record.hpp"
#include "datasets/grasps/text_io.hpp"
#include "datasets/torch/pt.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "tests/data/pickle_asm.hpp"

namespace fs = std::filesystem;
using namespace funco;
using namespace funco::grasps;
using ::testing::HasSubstr;

using funco::test::expect_input_error;

namespace {

// Elementary rotations written out by hand (independent of Eigen's AngleAxis).
Eigen::Matrix3d Rx(double a) {
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return R;
}
Eigen::Matrix3d Ry(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return R;
}
Eigen::Matrix3d Rz(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return R;
}

std::vector<GraspRecord> sample_records(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<GraspRecord> out;
  const char* hands[] = {"allegro", "barrett", "shadowhand"};
  const int dofs[] = {16, 8, 22};
  for (size_t i = 0; i < n; ++i) {
    GraspRecord r;
    int h = int(i % 3);
    r.hand = hands[h];
    r.object = i % 2 ? "contactdb+apple" : "ycb+mug";
    r.T_w.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.2;
    r.T_w.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    r.q = Eigen::VectorXd::NullaryExpr(dofs[h], [&] { return u(rng) * 1.5; });
    if (i % 4 == 0) r.method = "synth";
    if (i % 3 == 1) r.seed = int64_t(i) * 1000003 - 7;
    if (i % 5 == 2) r.score = u(rng);
    out.push_back(r);
  }
  return out;
}

void expect_records_near(const std::vector<GraspRecord>& a, const std::vector<GraspRecord>& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE("record " + std::to_string(i));
    EXPECT_EQ(a[i].hand, b[i].hand);
    EXPECT_EQ(a[i].object, b[i].object);
    EXPECT_EQ(a[i].method, b[i].method);
    EXPECT_EQ(a[i].seed, b[i].seed);
    EXPECT_EQ(a[i].score.has_value(), b[i].score.has_value());
    if (a[i].score && b[i].score) {
      EXPECT_NEAR(*a[i].score, *b[i].score, tol);
    }
    EXPECT_LE((a[i].T_w.matrix() - b[i].T_w.matrix()).cwiseAbs().maxCoeff(), tol);
    ASSERT_EQ(a[i].q.size(), b[i].q.size());
    EXPECT_LE((a[i].q - b[i].q).cwiseAbs().maxCoeff(), tol);
  }
}

}  // namespace

TEST(Euler, MatchesDirectCompositionAndRoundTrips) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ang(-M_PI, M_PI), half(-M_PI / 2 + 1e-3, M_PI / 2 - 1e-3);
  for (int i = 0; i < 2000; ++i) {
    double r = ang(rng), p = half(rng), y = ang(rng);
    Eigen::Matrix3d direct = Rx(r) * Ry(p) * Rz(y);
    Eigen::Matrix3d R = euler_xyz_to_matrix(r, p, y);
    ASSERT_LE((R - direct).cwiseAbs().maxCoeff(), 1e-15);
    Eigen::Vector3d e = matrix_to_euler_xyz(R);
    // Away from the lock the angles themselves come back.
    EXPECT_NEAR(e(0), r, 1e-9);
    EXPECT_NEAR(e(1), p, 1e-9);
    EXPECT_NEAR(e(2), y, 1e-9);
  }
  // Random rotations (not generated from angles): matrix → angles → matrix.
  std::normal_distribution<double> g;
  for (int i = 0; i < 2000; ++i) {
    Eigen::Matrix3d R = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
    Eigen::Vector3d e = matrix_to_euler_xyz(R);
    EXPECT_LE((Rx(e(0)) * Ry(e(1)) * Rz(e(2)) - R).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_LE(std::fabs(e(1)), M_PI / 2);
  }
}

TEST(Euler, GimbalLockReproducesRotation) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ang(-M_PI, M_PI);
  for (double sign : {1.0, -1.0})
    for (double eps : {0.0, 1e-16, 1e-14, 1e-12, 1e-10, 1e-8, 1e-6, 1e-4})
      for (int k = 0; k < 50; ++k) {
        double r = ang(rng), y = ang(rng), p = sign * (M_PI / 2 - eps);
        Eigen::Matrix3d R = Rx(r) * Ry(p) * Rz(y);
        Eigen::Vector3d e = matrix_to_euler_xyz(R);
        ASSERT_TRUE(e.allFinite());
        EXPECT_LE((Rx(e(0)) * Ry(e(1)) * Rz(e(2)) - R).cwiseAbs().maxCoeff(), 1e-13) << "eps " << eps;
        EXPECT_NEAR(e(1), p, 1e-7);
        if (eps == 0.0) {
          // At the lock only roll + sign·yaw is defined; the convention puts it all in roll.
          EXPECT_NEAR(e(2), 0.0, 1e-6);
          double s = std::remainder(e(0) - (r + sign * y), 2 * M_PI);
          EXPECT_NEAR(s, 0.0, 1e-9);
        }
      }
}

TEST(Euler, PoseSixVectorIsTheVirtualJointChain) {
  // D(R,O)'s chain: prismatic x, y, z then revolute x, y, z — a point p in the wrist frame lands at
  // t + Rx(Ry(Rz p)). Check the 6-vector conversion both ways against that composition.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    Vector6d v;
    v << u(rng), u(rng), u(rng), u(rng) * 3, u(rng) * 1.5, u(rng) * 3;
    Eigen::Isometry3d T = xyz_euler_to_pose(v);
    Eigen::Vector3d p(u(rng), u(rng), u(rng));
    Eigen::Vector3d chain = v.head<3>() + Rx(v(3)) * (Ry(v(4)) * (Rz(v(5)) * p));
    EXPECT_LE((T * p - chain).norm(), 1e-14);
    Vector6d back = pose_to_xyz_euler(T);
    EXPECT_LE((back - v).cwiseAbs().maxCoeff(), 1e-12);
  }
  GraspRecord r;
  r.q = Eigen::VectorXd::LinSpaced(4, 0.1, 0.4);
  r.T_w = xyz_euler_to_pose((Vector6d() << 0.1, 0.2, 0.3, 0.4, 0.5, 0.6).finished());
  Eigen::VectorXd dq = to_dro_q(r);
  ASSERT_EQ(dq.size(), 10);
  EXPECT_NEAR(dq(5), 0.6, 1e-12);
  EXPECT_EQ(dq(9), 0.4);
  GraspRecord s;
  set_from_dro_q(s, dq);
  EXPECT_LE((s.T_w.matrix() - r.T_w.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(s.q, r.q);
}

TEST(GraspText, CsvAndJsonlRoundTripBothLayouts) {
  fs::path dir = make_temp_dir("grasps");
  auto recs = sample_records(60, 5);
  for (Layout layout : {Layout::Pose, Layout::Dro}) {
    write_csv(dir / "g.csv", recs, layout);
    expect_records_near(recs, read_csv(dir / "g.csv"), 1e-12);
    write_jsonl(dir / "g.jsonl", recs, layout);
    expect_records_near(recs, read_jsonl(dir / "g.jsonl"), 1e-12);
  }
  // Pose layout keeps joints and translation bit-exact (shortest round-trip decimal text).
  write_csv(dir / "g.csv", recs);
  auto back = read_grasps(dir / "g.csv");
  for (size_t i = 0; i < recs.size(); ++i) {
    EXPECT_EQ(back[i].q, recs[i].q);
    EXPECT_EQ(back[i].T_w.translation(), recs[i].T_w.translation());
  }
  std::string head = read_file(dir / "g.csv").substr(0, 60);
  EXPECT_THAT(head, HasSubstr("hand,object,tx,ty,tz,qw,qx,qy,qz,q,method,seed,score"));
}

TEST(GraspText, CsvValidationNamesFileLineColumn) {
  const std::string h = "hand,object,tx,ty,tz,qw,qx,qy,qz,q\n";
  const std::string ok = "allegro,ycb+mug,0.1,0.2,0.3,1,0,0,0,0.1 0.2 0.3\n";
  EXPECT_EQ(parse_csv(h + ok, "g.csv").size(), 1u);
  expect_input_error([&] { parse_csv(h + ok + "allegro,ycb+mug,0.1,0.2,0.3,1,0,0\n", "g.csv"); }, {"g.csv:3", "has 8 columns, the header has 10"});
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,nan,0.2,0.3,1,0,0,0,0.1\n", "g.csv"); }, {"g.csv:2:3: column 'tx'", "NaN/Inf"});
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,0,0,0,1,0,0,0,0.1 inf\n", "g.csv"); }, {"g.csv:2:10: column 'q' (value 1)", "NaN/Inf"});
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,0,0,0,1,0,0,0,0.1 x\n", "g.csv"); }, {"g.csv:2:10", "not a number: 'x'"});
  // Overflow is refused (it used to read as 0); underflow is the number 0; a wrist 1e308 m away is no grasp.
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,1e999,0,0,1,0,0,0,0.1\n", "g.csv"); }, {"g.csv:2:3", "out of range: '1e999'"});
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,0,0,0,1,0,0,0,-1e999\n", "g.csv"); }, {"g.csv:2:10", "out of range"});
  EXPECT_EQ(parse_csv(h + "allegro,ycb+mug,1e-999,0,0,1,0,0,0,0.1\n", "g.csv")[0].T_w.translation().x(), 0.0);
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,1e308,0,0,1,0,0,0,0.1\n", "g.csv"); }, {"g.csv:2:3: column 'tx'", "not a grasp"});
  // Physically absurd values name their column: a wrist coordinate beyond 10 m, a joint or Euler angle beyond 100.
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,0,-11,0,1,0,0,0,0.1\n", "g.csv"); }, {"g.csv:2:4: column 'ty'", "-11 m", "not a grasp"});
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,0,0,0,1,0,0,0,0.1 1e308\n", "g.csv"); },
                     {"g.csv:2:10: column 'q' (value 1)", "1e+308", "not a joint value"});
  expect_input_error([&] { parse_csv("hand,object,dro_q\nallegro,ycb+mug,0 0 0 0 1e300 0 0.1\n", "g.csv"); },
                     {"g.csv:2:3: column 'dro_q' (value 4)", "not a joint value"});
  expect_input_error([&] { parse_csv("hand,object,dro_q\nallegro,ycb+mug,0 0 50 0 0 0 0.1\n", "g.csv"); },
                     {"g.csv:2:3: column 'dro_q' (value 2)", "not a grasp"});
  expect_input_error([&] { parse_csv(h + "allegro,ycb+mug,0,0,0,1.1,0,0,0,0.1\n", "g.csv"); }, {"g.csv:2:6", "norm 1.1"});
  // Within 1e-3 of unit norm: normalised, not rejected.
  auto r = parse_csv(h + "allegro,ycb+mug,0,0,0,0.7074,0.7074,0,0,0.1\n", "g.csv");
  EXPECT_NEAR(Eigen::AngleAxisd(r[0].T_w.linear()).angle(), M_PI / 2, 1e-12);
  expect_input_error([&] { parse_csv("hand,object,tx,ty,tz,qw,qx,qy,qz,q,colour\n", "g.csv"); }, {"g.csv:1:11", "unknown column 'colour'"});
  expect_input_error([&] { parse_csv("hand,object,tx,ty,tz,qw,qx,qy,q\n", "g.csv"); }, {"g.csv:1", "missing column 'qz'"});
  expect_input_error([&] { parse_csv("hand,object,dro_q,tx\n", "g.csv"); }, {"mixes the pose and D(R,O) layouts"});
  expect_input_error([&] { parse_csv("", "g.csv"); }, {"g.csv", "empty file"});
  expect_input_error([&] { parse_csv(h + ok + "allegro,ycb+mug,0,0,0,1,0,0,0,0.1 0.2\n", "g.csv"); },
                     {"g.csv:3", "'allegro' has 2 joints here but 3 on line 2"});
  expect_input_error([&] { parse_csv("hand,object,dro_q,seed\nallegro,ycb+mug,0 0 0 0 0 0 1,1.5\n", "g.csv"); },
                     {"g.csv:2:4: column 'seed'", "not an integer"});
  expect_input_error([&] { parse_csv("hand,object,dro_q\nallegro,ycb+mug,0 0 0 0 0\n", "g.csv"); }, {"g.csv:2:3", "at least 6 values"});
  // D(R,O) layout read: euler → rotation.
  auto d = parse_csv("hand,object,dro_q\nallegro,ycb+mug,0.1 0 0 0 0 1.5707963267948966 0.5\n", "g.csv");
  EXPECT_NEAR((d[0].T_w.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 0, 1e-12);
  EXPECT_EQ(d[0].q.size(), 1);
}

TEST(GraspText, JsonlValidationNamesFileLineKey) {
  const std::string ok = R"({"hand":"allegro","object":"ycb+mug","t":[0,0,0],"quat_wxyz":[1,0,0,0],"q":[0.1]})";
  EXPECT_EQ(parse_jsonl(ok + "\n\n" + ok + "\n", "g.jsonl").size(), 2u);
  expect_input_error([&] { parse_jsonl(ok + "\n{\"hand\":", "g.jsonl"); }, {"g.jsonl:2", "invalid JSON"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a","object":"b","t":[0,0,0],"quat_wxyz":[1,0,0,0],"q":[],"colour":1})", "g.jsonl"); },
                     {"g.jsonl:1:colour", "unknown key"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a","object":"b","t":[0,0],"quat_wxyz":[1,0,0,0],"q":[]})", "g.jsonl"); },
                     {"g.jsonl:1:t", "expected 3 numbers, got 2"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a","object":"b","t":[0,0,1e999],"quat_wxyz":[1,0,0,0],"q":[]})", "g.jsonl"); },
                     {"g.jsonl:1", "number overflow"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a","object":"b","t":[0,0,1e308],"quat_wxyz":[1,0,0,0],"q":[]})", "g.jsonl"); },
                     {"g.jsonl:1:t[2]", "not a grasp"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a","object":"b","t":[0,0,0],"quat_wxyz":[1,0,0,0],"q":[0,-1e200]})", "g.jsonl"); },
                     {"g.jsonl:1:q[1]", "not a joint value"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a","object":"b","dro_q":[0,0,0,1e9,0,0]})", "g.jsonl"); },
                     {"g.jsonl:1:dro_q[3]", "not a joint value"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a","object":"b","t":[0,0,0],"quat_wxyz":[2,0,0,0],"q":[]})", "g.jsonl"); },
                     {"g.jsonl:1:quat_wxyz", "norm 2"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a","object":"b","dro_q":[0,0,0,0,0,0],"q":[]})", "g.jsonl"); }, {"mixes the two layouts"});
  expect_input_error([&] { parse_jsonl(R"({"hand":"a b","object":"c","dro_q":[0,0,0,0,0,0]})", "g.jsonl"); }, {"g.jsonl:1", "separator"});
  expect_input_error([&] { parse_jsonl(R"({"object":"c","dro_q":[0,0,0,0,0,0]})", "g.jsonl"); }, {"g.jsonl:1", "missing key 'hand'"});
}

// A line beyond kMaxLineBytes (1 MiB) is refused naming file:line before it is parsed: a 100 MB line of joint values
// used to be parsed for minutes. Through read_grasps too, as the commands read files.
TEST(GraspText, ALineBeyondOneMebibyteIsRefusedQuicklyNamingTheLine) {
  const std::string header = "hand,object,tx,ty,tz,qw,qx,qy,qz,q\n", row = "a,b,0,0,0,1,0,0,0,0.1\n";
  const std::string jrow = R"({"hand":"a","object":"b","t":[0,0,0],"quat_wxyz":[1,0,0,0],"q":[0.1]})" "\n";
  std::string joints(100'000'000, '0');
  for (size_t i = 1; i < joints.size(); i += 2) joints[i] = ' ';
  const auto t0 = std::chrono::steady_clock::now();
  expect_input_error([&] { parse_csv(header + row + "a,b,0,0,0,1,0,0,0," + joints + "\n", "g.csv"); },
                     {"g.csv:3: line of 100000018 bytes, beyond the limit of 1048576"});
  std::string jlong = R"({"hand":"a","object":"b","t":[0,0,0],"quat_wxyz":[1,0,0,0],"q":[)";
  for (size_t i = 0; i < 600'000; ++i) jlong += "0,";
  jlong += "0]}";
  expect_input_error([&] { parse_jsonl(jrow + "\n" + jlong + "\n", "g.jsonl"); }, {"g.jsonl:3: line of", "beyond the limit"});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  const fs::path file = make_temp_dir("long_line") / "g.csv";
  write_file_atomic(file, header + std::string(kMaxLineBytes + 1, 'x') + "\n");
  expect_input_error([&] { read_grasps(file); }, {file.string() + ":2: line of 1048577 bytes"});
  // At the limit the line is parsed (and refused for what it holds).
  expect_input_error([&] { parse_csv(header + std::string(kMaxLineBytes, 'x'), "g.csv"); }, {"g.csv:2: has 1 columns"});
}

TEST(GraspSetBinary, RoundTripManifestAndCorruption) {
  fs::path dir = make_temp_dir("fgs");
  auto recs = sample_records(300, 9);
  GraspSetManifest m;
  m.generator = "funco synth";
  m.generator_version = "1.2";
  m.seeds = {1, 2, 18446744073709551615ull};
  m.extra = {{"config", "abc"}};
  write_grasp_set(dir / "s.fgs", recs, m);
  GraspSet s = read_grasp_set(dir / "s.fgs");
  expect_records_near(recs, s.records, 1e-15);
  for (size_t i = 0; i < recs.size(); ++i) EXPECT_EQ(s.records[i].q, recs[i].q);  // joints bit-exact
  EXPECT_EQ(s.manifest.generator, "funco synth");
  EXPECT_EQ(s.manifest.seeds, m.seeds);
  EXPECT_EQ(s.manifest.total, 300);
  EXPECT_EQ(s.manifest.counts.at("allegro"), 100);
  EXPECT_EQ(s.manifest.extra["config"], "abc");
  EXPECT_EQ(read_grasp_set_manifest(dir / "s.fgs").total, 300);
  expect_records_near(recs, read_grasps(dir / "s.fgs"), 1e-15);

  std::string good = read_file(dir / "s.fgs");
  // Every single-byte flip anywhere (stride 13) and every truncation (stride 97) is detected.
  for (size_t i = 0; i < good.size(); i += 13) {
    std::string bad = good;
    bad[i] ^= 0x20;
    EXPECT_THROW(decode_grasp_set(bad, "flip.fgs"), CorruptCache) << "byte " << i;
  }
  for (size_t n = 0; n < good.size(); n += 97) EXPECT_THROW(decode_grasp_set(good.substr(0, n), "cut.fgs"), CorruptCache) << n;
  EXPECT_THROW(decode_grasp_set(good + "x", "long.fgs"), CorruptCache);
  // The uncompressed-size field (outside the checksum) set to 4.3 GB is refused before it is allocated.
  {
    uint64_t manifest_len = 0;
    std::memcpy(&manifest_len, good.data() + 12, 8);
    std::string big = good;
    const uint64_t claim = uint64_t(4300) << 20;
    std::memcpy(big.data() + 20 + manifest_len, &claim, 8);
    try {
      decode_grasp_set(big, "big.fgs");
      FAIL() << "a 4.3 GB claim was decoded";
    } catch (const CorruptCache& e) {
      EXPECT_NE(std::string(e.what()).find("big.fgs: implausible payload size"), std::string::npos) << e.what();
    }
  }
  // Empty set.
  write_grasp_set(dir / "e.fgs", {}, {});
  EXPECT_TRUE(read_grasp_set(dir / "e.fgs").records.empty());
  // The writer refuses invalid records.
  auto badrec = recs;
  badrec[3].q(0) = std::nan("");
  expect_input_error([&] { write_grasp_set(dir / "n.fgs", badrec, {}); }, {"n.fgs: record 3", "NaN"});
  badrec = recs;
  badrec[5].q(2) = 1e300;  // the binary formats have no columns: the record and joint are named
  expect_input_error([&] { write_grasp_set(dir / "n.fgs", badrec, {}); }, {"n.fgs: record 5", "joint 2 = 1e+300", "not a joint value"});
  EXPECT_FALSE(fs::exists(dir / "n.fgs"));
}

// The uncompressed-size field edited up to just under deflate's 1032:1 (a 1.4 MB set claiming ~1.4 GB) is not
// allocated: the payload grows with what the stream yields and the stream's end refuses the claim. It used to be
// allocated whole (std::bad_alloc under this limit). A claim below the real size is refused as well.
TEST(GraspSetBinary, EditedSizeFieldIsNotAllocated) {
  const std::string good = encode_grasp_set(sample_records(8000, 4), {});
  uint64_t manifest_len = 0, packed = 0;
  std::memcpy(&manifest_len, good.data() + 12, 8);
  std::memcpy(&packed, good.data() + 20 + manifest_len + 8, 8);
  const uint64_t claim = packed * 1000;
  ASSERT_GT(claim, uint64_t(1) << 30);
  std::string big = good;
  std::memcpy(big.data() + 20 + manifest_len, &claim, 8);
  std::string small = good;
  const uint64_t less = 1000;
  std::memcpy(small.data() + 20 + manifest_len, &less, 8);
  funco::test::AddressSpaceLimit limit(size_t(256) << 20);
  for (auto& [bytes, what] : {std::pair{&big, "shorter than its declared size"}, std::pair{&small, "longer than its declared size"}}) {
    try {
      decode_grasp_set(*bytes, "edited.fgs");
      ADD_FAILURE() << "an edited size field was decoded";
    } catch (const CorruptCache& e) {
      EXPECT_THAT(e.what(), HasSubstr("edited.fgs: compressed payload is damaged"));
      EXPECT_THAT(e.what(), HasSubstr(what));
    }
  }
}

TEST(CmapDataset, WriteTinyDatasetAndReadBack) {
  fs::path dir = make_temp_dir("cmap");
  auto recs = sample_records(12, 21);
  write_cmap_dataset(dir / "cmap_dataset.pt", recs);
  CmapDataset d = read_cmap_dataset(dir / "cmap_dataset.pt");
  ASSERT_EQ(d.records.size(), recs.size());
  for (size_t i = 0; i < recs.size(); ++i) {
    EXPECT_EQ(d.records[i].hand, recs[i].hand);
    EXPECT_EQ(d.records[i].object, recs[i].object);
    EXPECT_EQ(d.records[i].method, "cmap");
    EXPECT_LE((d.records[i].T_w.matrix() - recs[i].T_w.matrix()).cwiseAbs().maxCoeff(), 1e-6);  // float32 in the file
    EXPECT_LE((d.records[i].q - recs[i].q).cwiseAbs().maxCoeff(), 1e-6);
  }
  EXPECT_EQ(d.info.at("allegro").num_total, 4);
  EXPECT_EQ(d.info.at("allegro").num_per_object.at("ycb+mug"), 2);
  EXPECT_EQ(d.info.at("allegro").num_upper_object, 2);
  // Structure as D(R,O) reads it: torch.load(path)['metadata'][i] = (q tensor, object, robot).
  pt::PyValue v = pt::load(dir / "cmap_dataset.pt");
  pt::PyCursor c(v, "cmap_dataset.pt");
  EXPECT_EQ(c["metadata"][0][0].tensor({6 + 16}).dtype, pt::DType::Float32);
  EXPECT_EQ(c["metadata"][0][2].str(), "allegro");
  EXPECT_EQ(read_grasps(dir / "cmap_dataset.pt").size(), 12u);
}

// D(R,O)'s own files hold q[i] rows of one (N, 6+D) tensor per robot × object: views with offsets into a
// shared storage, and the heatmap variant puts a tensor first. Assembled opcode by opcode here.
TEST(CmapDataset, ReadsSharedStorageRowsAndHeatmapVariant) {
  using test::Asm;
  std::vector<float> q(2 * 8);
  for (size_t i = 0; i < q.size(); ++i) q[i] = 0.01f * float(i);
  std::vector<float> heat(3, 0.5f);
  Asm a;
  a.op('}').str("metadata").op(']').op('(');
  for (uint8_t row = 0; row < 2; ++row) {
    a.op('(');
    if (row == 1) a.tensor("FloatStorage", "1", 3, 0, {3, 1}, {1, 1});  // heatmap variant
    a.tensor("FloatStorage", "0", 16, uint8_t(row * 8), {8}, {1}).str("contactdb+apple").str("barrett").op('t');
  }
  a.op('e').op('s');
  std::string bytes = test::archive(a.done(), {{"0", test::raw(q)}, {"1", test::raw(heat)}});
  CmapDataset d = cmap_from_value(pt::load_bytes(bytes, "cmap_dataset.pt"), "cmap_dataset.pt");
  ASSERT_EQ(d.records.size(), 2u);
  EXPECT_TRUE(d.info.empty());
  for (size_t row = 0; row < 2; ++row) {
    const GraspRecord& r = d.records[row];
    EXPECT_EQ(r.hand, "barrett");
    EXPECT_EQ(r.object, "contactdb+apple");
    EXPECT_NEAR(r.T_w.translation().x(), q[row * 8], 1e-7);
    Eigen::Matrix3d R = Rx(q[row * 8 + 3]) * Ry(q[row * 8 + 4]) * Rz(q[row * 8 + 5]);
    EXPECT_LE((r.T_w.linear() - R).cwiseAbs().maxCoeff(), 1e-7);
    ASSERT_EQ(r.q.size(), 2);
    EXPECT_FLOAT_EQ(float(r.q(1)), q[row * 8 + 7]);
  }
  // A string where the q tensor belongs: the message points at it.
  Asm b;
  b.op('}').str("metadata").op(']').op('(').str("oops").str("contactdb+apple").str("barrett").op('t').op('a').op('s');
  expect_input_error([&] { cmap_from_value(pt::load_bytes(test::archive(b.done()), "cmap_dataset.pt"), "cmap_dataset.pt"); },
                     {"cmap_dataset.pt: metadata[0][0]: expected tensor, got str"});
}
