// Kinematics of the hand model: FK against transforms composed by hand, Jacobians against finite
// differences, D(R,O) layout round trips, sampling, and loader errors.
#include <gtest/gtest.h>

#include <urdf_parser/urdf_parser.h>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/hand/procedural.hpp"
#include "datasets/hand/urdf_loader.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "tests/support/support.hpp"

using namespace funco;
using Eigen::AngleAxisd, Eigen::Vector3d, Eigen::VectorXd;

namespace {

Pose random_pose(std::mt19937_64& rng) {
  Vector3d axis(uniform01(rng) - 0.5, uniform01(rng) - 0.5, uniform01(rng) - 0.5);
  return {AngleAxisd(3 * uniform01(rng), axis.normalized()).toRotationMatrix(),
          Vector3d(uniform01(rng), uniform01(rng), uniform01(rng)) * 0.2};
}

VectorXd random_q(const HandModel& m, std::mt19937_64& rng) {
  VectorXd q(m.dof());
  for (int i = 0; i < m.dof(); ++i) q[i] = m.lower[i] + uniform01(rng) * (m.upper[i] - m.lower[i]);
  return q;
}

Pose translation(double x, double y, double z) { return {Eigen::Matrix3d::Identity(), {x, y, z}}; }
Pose rotation(const Vector3d& axis, double a) { return {AngleAxisd(a, axis.normalized()).toRotationMatrix(), Vector3d::Zero()}; }

// Independent FK: walk urdfdom's own joint tree from the link up to the hand root.
Pose urdfdom_fk(const urdf::ModelInterface& model, const HandModel& m, const std::string& link, const Pose& T_w,
                const VectorXd& q) {
  std::vector<urdf::JointConstSharedPtr> chain;
  for (auto l = model.getLink(link); l && l->name != m.links[0].name; l = model.getLink(l->parent_joint->parent_link_name))
    chain.insert(chain.begin(), l->parent_joint);
  Pose T = T_w;
  for (auto& j : chain) {
    const auto& o = j->parent_to_joint_origin_transform;
    Pose origin{Eigen::Quaterniond(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z).toRotationMatrix(),
                {o.position.x, o.position.y, o.position.z}};
    T = T * origin;
    if (j->type == urdf::Joint::FIXED) continue;
    double v = 0;
    if (j->mimic) v = j->mimic->multiplier * q[m.dof_index(j->mimic->joint_name)] + j->mimic->offset;
    else v = q[m.dof_index(j->name)];
    Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
    T = T * (j->type == urdf::Joint::PRISMATIC ? Pose{Eigen::Matrix3d::Identity(), v * axis.normalized()} : rotation(axis, v));
  }
  return T;
}

void expect_pose_near(const Pose& a, const Pose& b, double tol) {
  EXPECT_LT((a.R - b.R).norm(), tol);
  EXPECT_LT((a.t - b.t).norm(), tol);
}

void check_jacobian(const HandModel& m, uint64_t seed) {
  std::mt19937_64 rng(seed);
  FkWorkspace ws(m), ws2(m);
  Eigen::MatrixXd J(3, 6 + m.dof());
  for (int trial = 0; trial < 5; ++trial) {
    Pose T = random_pose(rng);
    VectorXd q = random_q(m, rng);
    int link = int(rng() % m.links.size());
    Vector3d local(0.01, -0.02, 0.015);
    forward_kinematics(m, T, q, ws);
    Vector3d x = ws.link[link] * local;
    point_jacobian(m, ws, link, x, J);
    const double h = 1e-6;
    for (int c = 0; c < 6 + m.dof(); ++c) {
      auto eval = [&](double s) {
        Pose Tp = T;
        VectorXd qp = q;
        if (c < 3) Tp.t[c] += s;
        else if (c < 6) Tp = Pose{AngleAxisd(s, Vector3d::Unit(c - 3)).toRotationMatrix(), Vector3d::Zero()} * T;
        else qp[c - 6] += s;
        forward_kinematics(m, Tp, qp, ws2);
        return Vector3d(ws2.link[link] * local);
      };
      Vector3d fd = (eval(h) - eval(-h)) / (2 * h);
      EXPECT_LT((fd - J.col(c)).norm(), 1e-6) << m.name << " link " << m.links[link].name << " column " << c;
    }
  }
}

}  // namespace

TEST(Kinematics, ParametricFkMatchesHandComposedTransforms) {
  ParametricHandSpec spec;
  HandModel m = parametric_hand(spec);
  std::mt19937_64 rng(1);
  FkWorkspace ws(m);
  Pose T = random_pose(rng);
  VectorXd q = random_q(m, rng);
  forward_kinematics(m, T, q, ws);
  // index finger: abduction about +y at the palm's top edge, then three flexions about -x.
  double L = spec.finger_length, x = spec.palm_width / 2 - spec.palm_width * 0.5 / spec.fingers;
  auto qi = [&](const std::string& j) { return q[m.dof_index(j)]; };
  Pose expected = T * translation(x, 0, spec.palm_length) * rotation(Vector3d::UnitY(), qi("index_abd")) *
                  rotation(-Vector3d::UnitX(), qi("index_j1")) * translation(0, 0, 0.42 * L) *
                  rotation(-Vector3d::UnitX(), qi("index_j2")) * translation(0, 0, 0.33 * L) *
                  rotation(-Vector3d::UnitX(), qi("index_j3")) * translation(0, 0, 0.25 * L);
  expect_pose_near(ws.link[m.link_index("index_tip")], expected, 1e-12);
}

TEST(Kinematics, RealHandsFkMatchesUrdfdomChain) {
  FUNCO_REQUIRE_DATA();
  for (const auto& name : registered_hands()) {
    fs::path urdf = hand_urdf_path(test::data_dir(), name);
    HandModel m = load_hand_urdf(urdf, name);
    auto model = urdf::parseURDF(read_file(urdf));
    ASSERT_TRUE(model);
    std::mt19937_64 rng(2);
    FkWorkspace ws(m);
    for (int trial = 0; trial < 3; ++trial) {
      Pose T = random_pose(rng);
      VectorXd q = random_q(m, rng);
      forward_kinematics(m, T, q, ws);
      for (size_t k = 0; k < m.links.size(); ++k)
        expect_pose_near(ws.link[k], urdfdom_fk(*model, m, m.links[k].name, T, q), 1e-10);
    }
  }
}

TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  check_jacobian(parametric_hand(), 3);
  ParametricHandSpec two;
  two.fingers = 1;
  two.left = true;
  check_jacobian(parametric_hand(two), 4);
}

TEST(Kinematics, RealHandsJacobianMatchesFiniteDifferences) {
  FUNCO_REQUIRE_DATA();
  for (const auto& name : registered_hands()) check_jacobian(load_hand_urdf(hand_urdf_path(test::data_dir(), name), name), 5);
}

TEST(Kinematics, DroLayoutRoundTrips) {
  std::mt19937_64 rng(6);
  auto round_trip = [&](const HandModel& m) {
    for (int t = 0; t < 20; ++t) {
      Pose T = random_pose(rng), T2;
      VectorXd q = random_q(m, rng), q2;
      VectorXd dro = m.to_dro_q(T, q);
      ASSERT_EQ(dro.size(), m.dro_dim());
      m.from_dro_q(dro, T2, q2);
      expect_pose_near(T, T2, 1e-9);
      EXPECT_LT((q - q2).norm(), 1e-12);
    }
  };
  round_trip(parametric_hand());
  if (!test::data_dir().empty())
    for (const auto& name : registered_hands()) round_trip(load_hand_urdf(hand_urdf_path(test::data_dir(), name), name));
}

TEST(Kinematics, DroLayoutMatchesVirtualJointChain) {
  FUNCO_REQUIRE_DATA();
  // Treat the URDF's virtual joints as ordinary joints: the root link pose they give must equal T_w.
  fs::path urdf = hand_urdf_path(test::data_dir(), "allegro");
  HandModel m = load_hand_urdf(urdf, "allegro");
  ASSERT_TRUE(m.has_virtual_wrist);
  EXPECT_EQ(m.dof(), 16);
  EXPECT_EQ(m.dro_dim(), 22);
  VectorXd dro = VectorXd::LinSpaced(22, 0.1, 0.5);
  Pose T;
  VectorXd q;
  m.from_dro_q(dro, T, q);
  Pose chain = translation(dro[0], dro[1], dro[2]) * rotation(Vector3d::UnitX(), dro[3]) *
               rotation(Vector3d::UnitY(), dro[4]) * rotation(Vector3d::UnitZ(), dro[5]);
  expect_pose_near(T, chain, 1e-12);
  EXPECT_EQ(q[0], dro[6]);
}

TEST(Kinematics, EulerXyzHandlesGimbalLock) {
  for (double pitch : {M_PI / 2, -M_PI / 2}) {
    Vector3d e(0.3, pitch, -0.2);
    Eigen::Matrix3d R = euler_xyz_to_matrix(e);
    EXPECT_LT((euler_xyz_to_matrix(matrix_to_euler_xyz(R)) - R).norm(), 1e-12);
  }
}

TEST(Kinematics, SurfaceSamplingDeterministicAndOnSurface) {
  HandModel m = parametric_hand();
  auto a = sample_surface(m, 500, 42), b = sample_surface(m, 500, 42), c = sample_surface(m, 500, 43);
  ASSERT_EQ(a.size(), 500u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].p, b[i].p);
    EXPECT_NEAR(a[i].n.norm(), 1.0, 1e-9);
  }
  EXPECT_NE(a[0].p, c[0].p);
  // The palm box carries area share area(palm) / area(all): check the sample fraction against it.
  double total = 0;
  for (auto& l : m.links) total += l.visual.area();
  int palm = 0;
  for (auto& s : sample_surface(m, 20000, 1)) palm += s.link == 0;
  EXPECT_NEAR(palm / 20000.0, m.links[0].visual.area() / total, 0.015);
  // Points on the palm box lie on its faces.
  for (auto& s : a)
    if (s.link == 0) {
      Vector3d p = s.p - Vector3d(0, 0, 0.045);
      Vector3d h(0.04, 0.01, 0.045);
      EXPECT_LT((p.cwiseAbs() - h).maxCoeff(), 1e-9);
      EXPECT_GT((p.cwiseAbs() - h).maxCoeff(), -1e-9);
    }
}

TEST(Kinematics, MimicJointsFollowTheirLeader) {
  std::string urdf = R"(<robot name="m">
    <link name="base"><visual><geometry><box size="0.01 0.01 0.01"/></geometry></visual></link>
    <link name="a"/><link name="b"/>
    <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
    <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="ja" multiplier="2" offset="0.1"/></joint></robot>)";
  HandModel m = load_hand_urdf_string(urdf, ".", "mimic", "<mimic>");
  ASSERT_EQ(m.dof(), 1);
  EXPECT_EQ(m.dro_dim(), 8);
  FkWorkspace ws(m);
  VectorXd q(1);
  q << 0.3;
  forward_kinematics(m, Pose::identity(), q, ws);
  Eigen::Matrix3d expected = AngleAxisd(0.3 + 0.7, Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((ws.link[2].R - expected).norm(), 1e-12);
  EXPECT_NEAR(m.to_dro_q(Pose::identity(), q)[7], 0.7, 1e-12);
}

TEST(Loader, MalformedUrdfIsAnInputError) {
  try {
    load_hand_urdf_string("<robot name='x'><link name='a'>", ".", "x", "broken.urdf");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.urdf: not a valid URDF"), std::string::npos) << e.what();
  }
}

TEST(Loader, MissingMeshNamesLinkAndFile) {
  std::string urdf = R"(<robot name="x"><link name="palm"><visual><geometry><mesh filename="meshes/nope.stl"/></geometry></visual></link>
    <link name="f"/><joint name="j" type="revolute"><parent link="palm"/><child link="f"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>)";
  try {
    load_hand_urdf_string(urdf, "/tmp", "x", "hand.urdf");
    FAIL();
  } catch (const InputError& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("hand.urdf: link 'palm': mesh 'meshes/nope.stl' not found"), std::string::npos) << msg;
  }
}

TEST(Loader, MissingFileAndBadMesh) {
  EXPECT_THROW(load_hand_urdf("/nonexistent/hand.urdf"), InputError);
  fs::path dir = make_temp_dir("badmesh");
  write_file_atomic(dir / "bad.stl", "solid x\nthis is not an stl\n");
  EXPECT_THROW(load_mesh(dir / "bad.stl", {.weld_positions = false}), InputError);
}

TEST(Loader, PlainMakerUrdfWithPackagePathsAndMimic) {
  FUNCO_REQUIRE_DATA();
  HandModel m = load_hand_urdf(hand_urdf_path(test::data_dir(), "revo2"), "revo2");
  EXPECT_FALSE(m.has_virtual_wrist);
  EXPECT_EQ(m.dof(), 6);  // 11 movable joints, 5 of them mimic
  EXPECT_EQ(m.dro_links.size(), 11u);
  int with_mesh = 0;
  for (auto& l : m.links) with_mesh += !l.visual.empty();
  EXPECT_GE(with_mesh, 11);
}

// Joint order is the file's: commented-out joints and <transmission> mentions do not count; a 200,000-character
// comment (it overflowed the stack of the std::regex used before) is skipped.
TEST(Loader, JointOrderSkipsCommentsAndLongCommentsAreFine) {
  const std::string tail = R"(<link name="b"/><link name="a"/>
    <!-- <joint name="ghost" type="revolute"><parent link="p"/><child link="a"/></joint> -->
    <joint name="zeta" type="revolute"><parent link="p"/><child link="b"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
    <joint
      type="revolute" name='alpha'><parent link="p"/><child link="a"/><axis xyz="0 1 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
    <transmission name="t"><joint name="zeta"/></transmission></robot>)";
  const std::string urdf = "<robot name=\"x\"><!--" + std::string(200000, '-').replace(0, 1, " ") + " --><link name=\"p\"/>" + tail;
  HandModel m = load_hand_urdf_string(urdf, ".", "x", "long.urdf");
  EXPECT_EQ(m.dof_names, (std::vector<std::string>{"zeta", "alpha"}));
}

TEST(Loader, AJointCycleIsAnInputError) {
  // urdfdom accepts a link with two parents in some versions; the loader must not loop.
  const std::string urdf = R"(<robot name="x"><link name="p"/><link name="a"/><link name="b"/>
    <joint name="j1" type="revolute"><parent link="p"/><child link="a"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
    <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
    <joint name="j3" type="revolute"><parent link="b"/><child link="a"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>)";
  try {
    load_hand_urdf_string(urdf, ".", "x", "cycle.urdf");
    FAIL() << "a cycle loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cycle.urdf"), std::string::npos) << e.what();
  }
}
