// Functional correspondence: frames, closing rule, graph, mirroring, scaling and the annotation errors.
#include <gtest/gtest.h>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/hand/procedural.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "tests/support/support.hpp"

using namespace funco;
using Eigen::Vector3d, Eigen::VectorXd;

namespace {

std::vector<LoadedHand> all_hands() {
  std::vector<LoadedHand> hands;
  hands.push_back(load_hand({}, "parametric"));
  ParametricHandSpec left;
  left.left = true;
  left.fingers = 2;
  LoadedHand l{parametric_hand(left), parametric_hand_annotation_parsed(left), {}, {}};
  l.functional = build_functional(l.model, l.annotation);
  hands.push_back(std::move(l));
  if (!test::data_dir().empty())
    for (auto& name : registered_hands()) hands.push_back(load_hand(test::data_dir(), name));
  return hands;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string with_replaced(std::string s, const std::string& from, const std::string& to) {
  auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return s.replace(pos, from.size(), to);
}

}  // namespace

TEST(Functional, FramesOrthonormalAndRightHandedOnEveryHand) {
  for (auto& h : all_hands()) {
    FkWorkspace ws(h.model);
    std::mt19937_64 rng(1);
    for (int t = 0; t < 5; ++t) {
      forward_kinematics(h.model, Pose::identity(), sample_reference_config(h.model, rng), ws);
      EXPECT_LT(max_frame_orthonormality_error(h.functional, ws), 1e-9) << h.model.name;
    }
    for (auto& p : h.functional.parts) {
      EXPECT_NEAR(p.local.R.determinant(), 1.0, 1e-12) << h.model.name << " " << p.name;
      double w = 0;
      for (float x : p.region_weight) w += x;
      EXPECT_NEAR(w, 1.0, 1e-4) << h.model.name << " " << p.name;
    }
    EXPECT_EQ(h.functional.parts[0].slot, 0);
  }
}

TEST(Functional, ClosingJointsMovePartsAlongTheirClosingAxis) {
  for (auto& h : all_hands()) {
    const auto& fh = h.functional;
    const HandModel& m = h.model;
    FkWorkspace a(m), b(m);
    VectorXd q = fh.q_canon;
    int flexion = 0;
    for (int d = 0; d < m.dof(); ++d) {
      const JointRole& role = fh.roles[d];
      if (role.abduction) continue;
      ++flexion;
      VectorXd q2 = q;
      q2[d] += role.closing_sign * 1e-4;
      forward_kinematics(m, Pose::identity(), q, a);
      forward_kinematics(m, Pose::identity(), q2, b);
      std::vector<Pose> pa, pb;
      part_poses(fh, a, pa);
      part_poses(fh, b, pb);
      // The deciding part moves along +closing, and no other part moves against its own closing axis.
      for (size_t i = 1; i < fh.parts.size(); ++i) {
        Vector3d v = pb[i].t - pa[i].t;
        double along = v.dot(pa[i].R.col(1));
        if (int(i) == role.part) EXPECT_GT(along, 0.3 * v.norm()) << m.name << " " << m.dof_names[d] << " " << fh.parts[i].name;
        else if (v.norm() > 1e-9 && std::abs(along) > 0.5 * v.norm()) EXPECT_GT(along, 0) << m.name << " " << m.dof_names[d] << " " << fh.parts[i].name;
      }
    }
    EXPECT_GT(flexion, 0) << m.name;
  }
}

TEST(Functional, GraphFollowsKinematicTree) {
  LoadedHand h = load_hand({}, "parametric");
  const auto& fh = h.functional;
  // wrist + thumb (4) + 3 fingers x 5
  EXPECT_EQ(fh.valid_parts(), 1 + 4 + 15);
  EXPECT_EQ(fh.edges.size(), size_t(fh.valid_parts() - 1));
  int tip = fh.slot_part[slot_index("index_tip")], wrist = 0;
  EXPECT_EQ(fh.hops(wrist, tip), 5);
  EXPECT_EQ(fh.hops(tip, fh.slot_part[slot_index("middle_tip")]), 10);
  EXPECT_EQ(fh.hops, fh.hops.transpose());
  EXPECT_EQ(fh.slot_part[slot_index("little_tip")], -1);
  // Closing rule: abduction joints stay put, flexion joints close with increasing angle on this hand.
  for (int d = 0; d < h.model.dof(); ++d) {
    bool abd = h.model.dof_names[d].find("_abd") != std::string::npos;
    EXPECT_EQ(fh.roles[d].abduction, abd) << h.model.dof_names[d];
    if (!abd) EXPECT_EQ(fh.roles[d].closing_sign, 1) << h.model.dof_names[d];
  }
}

TEST(Functional, MirroredLeftAndRightConventionsRoundTrip) {
  std::mt19937_64 rng(3);
  for (int t = 0; t < 10; ++t) {
    Pose p{Eigen::AngleAxisd(uniform01(rng) * 3, Vector3d(1, 2, 3).normalized()).toRotationMatrix(), Vector3d(0.1, 0.2, 0.3)};
    Pose back = mirror_lateral(mirror_lateral(p));
    EXPECT_LT((back.R - p.R).norm(), 1e-12);
    EXPECT_LT((back.t - p.t).norm(), 1e-12);
    EXPECT_NEAR(mirror_lateral(p).R.determinant(), 1.0, 1e-12);
  }
  // A right hand and its mirror image (the left parametric hand) give the same wrist-relative part poses
  // once the right one is mirrored into the left-hand convention: rotations exactly, origins up to the
  // sampling noise of the two (differently triangulated) interaction regions.
  ParametricHandSpec ls;
  ls.left = true;
  FunctionalOptions dense;
  dense.cloud_points = 20000;
  HandModel rm = parametric_hand(), lm = parametric_hand(ls);
  FunctionalHand rf = build_functional(rm, parametric_hand_annotation_parsed(), dense);
  FunctionalHand lf = build_functional(lm, parametric_hand_annotation_parsed(ls), dense);
  ASSERT_TRUE(rf.right_handed);
  ASSERT_FALSE(lf.right_handed);
  FkWorkspace wr(rm), wl(lm);
  VectorXd q = sample_reference_config(rm, rng);
  VectorXd ql = q;
  for (int d = 0; d < q.size(); ++d)  // a mirrored abduction joint turns the other way
    if (rm.dof_names[d].find("_abd") != std::string::npos) ql[d] = -q[d];
  forward_kinematics(rm, Pose::identity(), q, wr);
  forward_kinematics(lm, Pose::identity(), ql, wl);
  std::vector<Pose> pr, pl, rr, rl;
  part_poses(rf, wr, pr);
  part_poses(lf, wl, pl);
  wrist_relative(rf, pr, rr);
  wrist_relative(lf, pl, rl);
  ASSERT_EQ(rr.size(), rl.size());
  for (size_t i = 0; i < rr.size(); ++i) {
    EXPECT_LT((rr[i].R - rl[i].R).norm(), 1e-9) << rf.parts[i].name;
    EXPECT_LT((rr[i].t - rl[i].t).norm(), 1.5e-3) << rf.parts[i].name;
  }
  // Without mirroring the right hand's parts sit on the other side: the test above is not vacuous.
  Pose unmirrored = pr[0].inverse() * pr[rf.slot_part[slot_index("thumb_tip")]];
  EXPECT_GT((unmirrored.t - rl[rf.slot_part[slot_index("thumb_tip")]].t).norm(), 0.02);
}

TEST(Functional, FingerScalingStretchesFingersOnly) {
  LoadedHand h = load_hand({}, "parametric");
  for (double s : {0.8, 1.2}) {
    HandModel scaled = scale_fingers(h.model, h.functional, s);
    FunctionalHand fs = build_functional(scaled, h.annotation);
    FkWorkspace a(h.model), b(scaled);
    forward_kinematics(h.model, Pose::identity(), h.functional.q_canon, a);
    forward_kinematics(scaled, Pose::identity(), fs.q_canon, b);
    int tip = h.model.link_index("index_tip"), base = h.model.link_index("index_knuckle");
    double len0 = (a.link[tip].t - a.link[base].t).norm(), len1 = (b.link[tip].t - b.link[base].t).norm();
    EXPECT_NEAR(len1 / len0, s, 1e-9);
    EXPECT_LT((a.link[base].t - b.link[base].t).norm(), 1e-12);  // palm unchanged
    EXPECT_EQ(scaled.lower, h.model.lower);
    EXPECT_NEAR(scaled.links[0].visual.area(), h.model.links[0].visual.area(), 1e-12);
  }
}

TEST(Functional, FingerScaledHandByName) {
  EXPECT_EQ(finger_scaled_name("leaphand", 1.2), "leaphand@fingers1.20");
  EXPECT_EQ(finger_scaled_name("leaphand", 1.0), "leaphand");
  const HandName n = parse_hand_name("leaphand@fingers0.80");
  EXPECT_EQ(n.base, "leaphand");
  EXPECT_DOUBLE_EQ(n.finger_scale, 0.8);
  EXPECT_EQ(parse_hand_name("allegro").finger_scale, 1.0);
  for (const char* bad : {"leaphand@fingers", "leaphand@fingers3", "leaphand@fingers1.2x", "@fingers1.1", "leaphand@fingers-1"})
    EXPECT_THROW(parse_hand_name(bad), InputError) << bad;
  EXPECT_TRUE(is_seen_hand(finger_scaled_name(hand_split().seen.at(0), 1.1)));
  // Loaded by name, the variant is the stretched hand (the same as scale_fingers on the loaded one), under its own name.
  LoadedHand h = load_hand({}, "parametric"), v = load_hand({}, "parametric@fingers1.20");
  HandModel direct = scale_fingers(h.model, h.functional, 1.2);
  EXPECT_EQ(v.model.name, "parametric@fingers1.20");
  ASSERT_EQ(v.model.links.size(), direct.links.size());
  for (size_t k = 0; k < direct.links.size(); ++k) {
    EXPECT_LT((v.model.links[k].origin.t - direct.links[k].origin.t).norm(), 1e-12);
    EXPECT_NEAR(v.model.links[k].visual.area(), direct.links[k].visual.area(), 1e-12);
  }
  EXPECT_EQ(v.functional.parts.size(), h.functional.parts.size());
}

TEST(Functional, NodeAttributesAndAblations) {
  LoadedHand h = load_hand({}, "parametric");
  Eigen::MatrixXf A = h.functional.node_attributes(h.model);
  ASSERT_EQ(A.rows(), kSlots);
  ASSERT_EQ(A.cols(), kNodeAttr);
  int s = slot_index("index_proximal");
  EXPECT_EQ(A(s, int(PartType::Proximal)), 1);
  EXPECT_EQ(A(s, kPartTypes + int(Digit::Index)), 1);
  EXPECT_EQ(A(s, 20), 1);  // has a joint
  EXPECT_NEAR(A(s, 19), 1.5, 1e-6);
  EXPECT_EQ(A.row(slot_index("little_tip")).norm(), 0);
  FunctionalHand nofpa = build_functional(h.model, h.annotation, {false, true});
  EXPECT_EQ(nofpa.valid_parts(), int(h.model.links.size()));  // every link of this hand has geometry
  for (auto& p : nofpa.parts) EXPECT_EQ(p.region_weight.size(), size_t(128));
  FunctionalHand nocfa = build_functional(h.model, h.annotation, {true, false});
  for (auto& p : nocfa.parts) EXPECT_EQ(p.local.R, Eigen::Matrix3d::Identity());
}

TEST(Annotation, ErrorsNameFilePartAndField) {
  HandModel m = parametric_hand();
  std::string yaml = parametric_hand_annotation({});
  auto build = [&](const std::string& text) { return [&m, text] { build_functional(m, parse_annotation(text, "hand.yaml")); }; };
  EXPECT_NE(error_of(build(with_replaced(yaml, "proximal: [index_proximal]", "proximal: [index_prox]")))
                .find("hand.yaml: part index_proximal: links: unknown link 'index_prox'"), std::string::npos);
  EXPECT_NE(error_of(build(with_replaced(yaml, "middle: [index_middle]", "middle: [index_proximal]")))
                .find("hand.yaml: part index_middle: links: link 'index_proximal' is already used by part index_proximal"),
            std::string::npos);
  std::string parallel = with_replaced(yaml, "proximal: [index_proximal]", "proximal: {links: [index_proximal], closing: [0, 0.01, 1]}");
  EXPECT_NE(error_of(build(parallel)).find("hand.yaml: part index_proximal: forward and closing axes are (nearly) parallel"),
            std::string::npos);
  std::string empty = with_replaced(yaml, "proximal: [index_proximal]", "proximal: {links: [index_proximal], region: {along: [0.0, 0.001], min_cos: 0.99}}");
  EXPECT_NE(error_of(build(empty)).find("hand.yaml: part index_proximal: region: selects no surface points"), std::string::npos);
  std::string order = with_replaced(with_replaced(yaml, "proximal: [index_proximal]", "proximal: [index_distal_tmp]"),
                                    "distal: [index_distal]", "distal: [index_proximal]");
  order = with_replaced(order, "[index_distal_tmp]", "[index_distal]");
  EXPECT_NE(error_of(build(order)).find("parts out of kinematic order"), std::string::npos);
  std::string flipped = with_replaced(yaml, "proximal: [index_proximal]", "proximal: {links: [index_proximal], closing: [0, -1, 0]}");
  EXPECT_NE(error_of(build(flipped)).find("closing"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_annotation("hand: x\nwrist: {links: [a], forward: [1,0,0], closing: [0,1,0]}\ndigits: {index: {parts: {knuckle: [b]}}}", "h.yaml"); })
                .find("h.yaml: digits.index.parts: unknown part 'knuckle'"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_annotation("hand: [unclosed", "bad.yaml"); }).find("bad.yaml: YAML syntax error"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_annotation("hand: x\nwrist: {links: [a], forward: [1,0], closing: [0,1,0]}\ndigits: {}", "h.yaml"); })
                .find("h.yaml: part wrist.forward: expected a list of 3 numbers"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_annotation("hand: x\nwrist: {links: [a], forward: [1,0,0], closing: [0,1,0], colour: red}\ndigits: {}", "h.yaml"); })
                .find("unknown field 'colour'"), std::string::npos);
}

// Wrong annotations that parse and used to pass --check (issue 29), each on a real hand: the error names the part the
// user has to edit. The shipped nine pass (all_hands above builds every one).
TEST(Annotation, GeometryChecksNameThePartToEdit) {
  FUNCO_REQUIRE_DATA();
  const fs::path file = annotation_path("allegro");
  const std::string yaml = read_file(file);
  HandModel m = load_hand(test::data_dir(), "allegro").model;
  auto error = [&](const std::string& text) {
    return error_of([&] { build_functional(m, parse_annotation(text, "allegro.yaml")); });
  };
  EXPECT_EQ(error(yaml), "(no error)");
  const std::string wrist = "wrist:\n  links: [base_link]\n  forward: [0, 0, 1]\n  closing: [1, 0, 0]\n";

  // The wrist's forward flipped: the hand would be generated upside down (0 of 180 grasps held).
  std::string e = error(with_replaced(yaml, wrist, "wrist:\n  links: [base_link]\n  forward: [0, 0, -1]\n  closing: [1, 0, 0]\n"));
  EXPECT_NE(e.find("part wrist: forward: should point from the thumb's base toward the other fingers' bases"), std::string::npos) << e;

  // Forward and closing swapped on every proximal link.
  std::string swapped = yaml;
  for (const char* link : {"link_1.0", "link_5.0", "link_9.0", "link_14.0"})
    swapped = with_replaced(swapped, std::string("proximal: [") + link + "]",
                            std::string("proximal: {links: [") + link + "], forward: [1, 0, 0], closing: [0, 0, 1]}");
  e = error(swapped);
  EXPECT_NE(e.find("proximal: forward: should point down the finger"), std::string::npos) << e;

  // A wrong closing sign on one part (index distal) is that part's error, not the next one's.
  e = error(with_replaced(yaml, "distal: [link_3.0]", "distal: {links: [link_3.0], closing: [-1, 0, 0]}"));
  EXPECT_NE(e.find("part index_distal: closing:"), std::string::npos) << e;
  e = error(with_replaced(yaml, "proximal: [link_5.0]", "proximal: {links: [link_5.0], closing: [-1, 0, 0]}"));
  EXPECT_NE(e.find("part middle_proximal: closing:"), std::string::npos) << e;

  // The wrist's closing flipped is the wrist's error, not the thumb's (nor the index's after "fixing" the thumb).
  e = error(with_replaced(yaml, wrist, "wrist:\n  links: [base_link]\n  forward: [0, 0, 1]\n  closing: [-1, 0, 0]\n"));
  EXPECT_NE(e.find("part wrist: closing:"), std::string::npos) << e;

  // A link of the URDF that the loader removed (D(R,O)'s virtual wrist chain) is named as such.
  e = error(with_replaced(yaml, "links: [base_link]", "links: [virtual_link_yaw]"));
  EXPECT_NE(e.find("unknown link 'virtual_link_yaw'"), std::string::npos) << e;
  EXPECT_NE(e.find("virtual wrist links, which are removed: the hand starts at link 'base_link'"), std::string::npos) << e;
}
