// `funco hands` (build/cached functional-part tensors), `funco annotate --check` (validate + render an
// annotation) and `funco bench hands`.
#include <chrono>
#include <cstdio>
#include <iomanip>
#include <sstream>

#include <urdf_parser/urdf_parser.h>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/hand/urdf_loader.hpp"
#include "models/hand/hand_render.hpp"
#include "models/hand/ik.hpp"
#include "models/hand/link_frames.hpp"
#include "models/render/canvas.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/hands.hpp"

namespace funco::cli {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::vector<std::string> chosen_hands(const std::vector<std::string>& hands, bool all) {
  if (all || hands.empty()) return registered_hands();
  return hands;
}

fs::path data_for(const Globals& g, const std::vector<std::string>& hands) {
  // A missing annotation is the clearer error, so it is reported before a missing data folder.
  for (const auto& h : hands)
    if (h != "parametric" && !fs::exists(annotation_path(h))) fail_input(h, "file not found");
  bool only_builtin = std::all_of(hands.begin(), hands.end(), [](auto& h) { return h == "parametric"; });
  return only_builtin ? g.optional_data_dir() : g.data_dir();
}

Registrar hands_cmd("hands", "build the functional-part tensors of hands (cached; a second run is a no-op)", [](CLI::App& sub, Globals& g) {
  static std::vector<std::string> hands;
  static bool all = false, no_fpa = false, no_cfa = false, force = false;
  sub.add_option("--hand", hands, "hand name (repeatable; 'parametric' is the built-in procedural hand)");
  sub.add_flag("--all", all, "every annotated hand (the default when no --hand is given)");
  sub.add_flag("--no-fpa", no_fpa, "ablation: one node per physical link with generic labels");
  sub.add_flag("--no-cfa", no_cfa, "ablation: native URDF link axes instead of canonical frames");
  sub.add_flag("--force", force, "rebuild even when the cache is fresh");
  sub.callback([&g] {
    auto list = chosen_hands(hands, all);
    FunctionalOptions opt;
    opt.fpa = !no_fpa;
    opt.cfa = !no_cfa;
    auto results = run_hands_stage(g.cache_dir(), data_for(g, list), list, opt, g.jobs, force);
    nlohmann::json out = {{"hands", nlohmann::json::array()}};
    std::ostringstream text;
    text << "hand              dof parts edges  max-ortho-err  cache\n";
    for (auto& r : results) {
      const HandTensors& t = r.tensors;
      out["hands"].push_back({{"name", r.hand}, {"dof", t.dof}, {"valid_parts", t.valid_count()},
                              {"slots", t.slot_names()}, {"edges", t.edges.size() / 2},
                              {"max_frame_orthonormality_error", t.max_ortho_error}, {"rebuilt", r.rebuilt}});
      text << strprintf("%-17s %3d %5d %5zu  %13.2e  %s\n", r.hand.c_str(), t.dof, t.valid_count(), t.edges.size() / 2,
                        t.max_ortho_error, r.rebuilt ? "built" : "cached");
    }
    emit(g, out, text.str());
  });
});

std::string fmt_vec(const Eigen::Vector3d& v) {
  std::ostringstream o;
  o << std::showpos << std::fixed << std::setprecision(3) << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return o.str();
}

nlohmann::json vec_json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// `annotate --frames`: the link frames of docs/annotation.md step 2, as text (and JSON) and as a render.
void print_link_frames(const Globals& g, const HandModel& m, const std::string& render) {
  const Eigen::VectorXd q = open_pose(m);
  const auto frames = link_frames(m, q);
  std::ostringstream text;
  text << std::fixed << std::setprecision(3);
  nlohmann::json links = nlohmann::json::array();
  text << m.name << " (" << m.source << "): " << frames.size() << " links, " << m.dof()
       << " joints; open pose (every joint at 0, clamped into its limits); positions in metres, axes in the frame of "
       << frames[0].link << "\n";
  for (const auto& f : frames) {
    text << "[" << f.index << "] " << f.link;
    nlohmann::json j = {{"index", f.index}, {"link", f.link}, {"parent", f.parent}, {"origin", vec_json(f.pose.t)},
                        {"x", vec_json(f.pose.R.col(0))}, {"y", vec_json(f.pose.R.col(1))}, {"z", vec_json(f.pose.R.col(2))}};
    if (!f.parent.empty()) {
      text << "  (child of " << f.parent << " by " << f.joint_type << " " << f.joint << ")";
      j["joint"] = f.joint, j["joint_type"] = f.joint_type;
    }
    text << "\n    origin " << fmt_vec(f.pose.t) << "  x " << fmt_vec(f.pose.R.col(0)) << "  y " << fmt_vec(f.pose.R.col(1))
         << "  z " << fmt_vec(f.pose.R.col(2)) << "\n";
    if (f.dof >= 0) {
      text << "    joint axis " << fmt_vec(f.joint_axis) << " in the link frame (" << nearest_axis(f.joint_axis) << "); q "
           << f.q << " in [" << f.lower << ", " << f.upper << "]" << (f.clamped ? ", CLAMPED from 0" : "")
           << (f.mimic ? " (mimics " + m.dof_names[size_t(f.dof)] + ")" : "") << "\n";
      j["joint_axis"] = vec_json(f.joint_axis), j["q"] = f.q, j["limits"] = {f.lower, f.upper}, j["clamped"] = f.clamped;
      if (f.mimic) j["mimics"] = m.dof_names[size_t(f.dof)];
    }
    if (f.has_geometry) {
      text << "    geometry box " << fmt_vec(f.extent_lo) << " .. " << fmt_vec(f.extent_hi) << " (link frame)\n";
      j["geometry_box"] = {vec_json(f.extent_lo), vec_json(f.extent_hi)};
    }
    if (f.has_child) {
      double c = 0;
      const std::string a = nearest_axis(f.child_offset, &c);
      text << "    child origin " << fmt_vec(f.child_offset) << " (link frame)";
      if (a.empty()) text << ": at this link's origin\n";
      else text << ": along " << a << ", cos " << std::setprecision(2) << c << std::setprecision(3) << "\n";
      j["child_offset"] = vec_json(f.child_offset);
    }
    links.push_back(std::move(j));
  }
  if (!render.empty()) {
    write_png(render, render_link_frames(m, q));
    text << "render: " << render << "\n";
  }
  emit(g, {{"hand", m.name}, {"source", m.source}, {"links", links}, {"render", render}}, text.str());
}

Registrar annotate_cmd("annotate", "validate a hand's functional annotation and render it; --frames: the URDF's link frames",
                       [](CLI::App& sub, Globals& g) {
  static std::string hand, render, urdf;
  static bool check = false, frames = false;
  auto* hand_opt = sub.add_option("--hand", hand, "hand name or path to an annotation YAML");
  auto* urdf_opt = sub.add_option("--urdf", urdf, "with --frames: a URDF before any annotation exists");
  hand_opt->excludes(urdf_opt);
  sub.add_flag("--check", check, "validate the annotation (errors name file, part and field)");
  sub.add_flag("--frames", frames, "print every link's frame, joint axis, geometry box and child offset in the open pose "
                                   "(docs/annotation.md step 2); --render draws the link axes");
  sub.add_option("--render", render, "write a PNG with parts coloured, regions and frames drawn");
  sub.callback([&g] {
    if (hand.empty() && urdf.empty()) throw InputError("annotate: give --hand H (or --urdf PATH with --frames)");
    if (!urdf.empty()) {
      if (!frames) throw InputError("annotate --urdf: only with --frames (an annotation is checked with --hand)");
      return print_link_frames(g, load_hand_urdf(urdf), render);
    }
    if (frames) {
      if (hand == "parametric") return print_link_frames(g, load_hand(fs::path(), hand).model, render);
      return print_link_frames(g, load_hand_urdf(hand_urdf_path(data_for(g, {hand}), hand)), render);
    }
    LoadedHand h = load_hand(data_for(g, {hand}), hand);
    const auto& fh = h.functional;
    nlohmann::json parts = nlohmann::json::array(), joints = nlohmann::json::array();
    std::ostringstream text;
    text << h.annotation.hand << ": " << (h.annotation.file.empty() ? "built-in" : h.annotation.file.string()) << " is valid\n";
    for (auto& p : fh.parts) {
      std::vector<std::string> links;
      for (int k : p.links) links.push_back(h.model.links[k].name);
      int region = 0;
      for (float w : p.region_weight) region += w > 0;
      parts.push_back({{"slot", p.name}, {"links", links}, {"frame_link", h.model.links[p.frame_link].name},
                       {"region_points", region}, {"parent", fh.parts[std::max(p.parent, 0)].name}});
      text << "  " << p.name << ": " << links.size() << " link(s), frame " << h.model.links[p.frame_link].name
           << ", region " << region << "/" << p.region_weight.size() << " points\n";
    }
    for (int d = 0; d < h.model.dof(); ++d) {
      const JointRole& r = fh.roles[d];
      std::string role = r.abduction ? "stays" : (r.closing_sign > 0 ? "closes+" : "closes-");
      joints.push_back({{"joint", h.model.dof_names[d]}, {"role", role},
                        {"part", r.part >= 0 ? fh.parts[r.part].name : ""}});
      text << "  joint " << h.model.dof_names[d] << ": " << role << (r.part >= 0 ? " (" + fh.parts[r.part].name + ")" : "") << "\n";
    }
    if (!render.empty()) {
      write_png(render, render_functional_hand(h.model, fh, fh.q_canon));
      text << "  render: " << render << "\n";
    }
    emit(g, {{"hand", h.annotation.hand}, {"valid", true}, {"parts", parts}, {"joints", joints}, {"render", render}}, text.str());
  });
});

// Naive FK as a straightforward implementation would write it: walk urdfdom's tree by name per link.
struct NaiveFk {
  urdf::ModelInterfaceSharedPtr model;
  std::vector<std::string> links;
  void run(const HandModel& m, const Eigen::VectorXd& q, std::vector<Eigen::Isometry3d>& out) const {
    out.resize(links.size());
    for (size_t i = 0; i < links.size(); ++i) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      for (auto l = model->getLink(links[i]); l && l->name != m.links[0].name; l = model->getLink(l->parent_joint->parent_link_name)) {
        auto j = l->parent_joint;
        const auto& o = j->parent_to_joint_origin_transform;
        Eigen::Isometry3d J = Eigen::Isometry3d::Identity();
        J.translate(Eigen::Vector3d(o.position.x, o.position.y, o.position.z));
        J.rotate(Eigen::Quaterniond(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z));
        if (j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS) {
          int d = m.dof_index(j->mimic ? j->mimic->joint_name : j->name);
          double v = j->mimic ? j->mimic->multiplier * q[d] + j->mimic->offset : q[d];
          J.rotate(Eigen::AngleAxisd(v, Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z)));
        }
        T = J * T;
      }
      out[i] = T;
    }
  }
};

template <class F>
double time_per_call(F&& f, double budget = 0.3) {
  int n = 0;
  auto t0 = Clock::now();
  do {
    for (int i = 0; i < 16; ++i) f();
    n += 16;
  } while (seconds_since(t0) < budget);
  return seconds_since(t0) / n;
}

BenchRegistrar bench_hands("hands", [](const Globals& g) {
  std::vector<BenchResult> out;
  fs::path data = g.optional_data_dir();
  std::vector<std::string> hands = data.empty() ? std::vector<std::string>{"parametric"} : registered_hands();
  fs::path scratch = make_temp_dir("bench_hands");
  auto t0 = Clock::now();
  run_hands_stage(scratch / "a", data, hands, {}, 1, true);
  double one = seconds_since(t0);
  t0 = Clock::now();
  run_hands_stage(scratch / "b", data, hands, {}, g.jobs, true);
  double all = seconds_since(t0);
  t0 = Clock::now();
  run_hands_stage(scratch / "b", data, hands, {}, g.jobs, false);
  double cached = seconds_since(t0);
  fs::remove_all(scratch);
  out.push_back({"build " + std::to_string(hands.size()) + " hands from scratch, all cores", all, "s", one, one / all});
  out.push_back({"rerun on a fresh cache (no-op)", cached, "s", all, all / cached});
  for (const auto& name : hands) {
    if (name != "allegro" && name != "shadowhand" && name != "parametric") continue;
    LoadedHand h = load_hand(data, name);
    const HandModel& m = h.model;
    FkWorkspace ws(m);
    Eigen::VectorXd q = m.mid();
    double fk = time_per_call([&] { forward_kinematics(m, Pose::identity(), q, ws); });
    std::optional<double> naive;
    if (name != "parametric") {
      NaiveFk nf{urdf::parseURDF(read_file(hand_urdf_path(data, name))), {}};
      for (auto& l : m.links) nf.links.push_back(l.name);
      std::vector<Eigen::Isometry3d> poses;
      naive = time_per_call([&] { nf.run(m, q, poses); });
    }
    out.push_back({name + ": FK all " + std::to_string(m.links.size()) + " links (baseline: naive urdfdom walk)", fk * 1e6,
                   "us", naive ? std::optional<double>(*naive * 1e6) : std::nullopt,
                   naive ? std::optional<double>(*naive / fk) : std::nullopt});
    Eigen::MatrixXd J(3, 6 + m.dof());
    int tip = int(m.links.size()) - 1;
    Eigen::Vector3d x = ws.link[tip].t;
    double jac = time_per_call([&] { point_jacobian(m, ws, tip, x, J); });
    FkWorkspace ws2(m);
    double fd = time_per_call([&] {  // finite-difference Jacobian: 2 FK per joint
      for (int c = 0; c < m.dof(); ++c) {
        Eigen::VectorXd qp = q;
        qp[c] += 1e-6;
        forward_kinematics(m, Pose::identity(), qp, ws2);
        qp[c] -= 2e-6;
        forward_kinematics(m, Pose::identity(), qp, ws2);
      }
    });
    out.push_back({name + ": point Jacobian (baseline: finite differences)", jac * 1e6, "us", fd * 1e6, fd / jac});
    // IK on the hand's own part positions from a wrist 2 cm / 10 degrees off and a reference configuration.
    IkSolver ik(m, h.functional);
    Eigen::VectorXd q_goal = m.lower + 0.6 * (m.upper - m.lower);
    forward_kinematics(m, Pose::identity(), q_goal, ws);
    std::vector<Eigen::Vector3d> targets;
    for (auto& p : h.functional.parts) targets.push_back(ws.link[p.frame_link] * p.local.t);
    std::vector<double> weights(targets.size(), 1.0);
    Pose start{Eigen::AngleAxisd(0.17, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(0.02, 0, -0.01)};
    std::mt19937_64 rng(1);
    Eigen::VectorXd q_ref = sample_reference_config(m, rng);
    double rms = 0;
    int iters = 0;
    double t_ik = time_per_call([&] {
      const IkResult& r = ik.solve(targets, weights, start, q_ref);
      rms = r.rms_error, iters = r.iterations;
    });
    out.push_back({name + ": IK solve (" + std::to_string(iters) + " LM iterations, rms " +
                       std::to_string(rms * 1e3).substr(0, 6) + " mm; baseline: 1 ms goal)",
                   t_ik * 1e3, "ms", 1.0, 1.0 / (t_ik * 1e3)});
  }
  return out;
});

}  // namespace
}  // namespace funco::cli
