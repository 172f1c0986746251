#include "models/hand/functional.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <set>

#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"

namespace funco {

namespace {

bool is_ancestor(const HandModel& m, int anc, int link) {  // anc is link or one of its ancestors
  for (int k = link; k >= 0; k = m.links[k].parent)
    if (k == anc) return true;
  return false;
}

Eigen::Vector3d facing_dir(const std::string& facing, const Eigen::Matrix3d& fcl) {
  if (facing == "any") return Eigen::Vector3d::Zero();
  double s = facing[0] == '-' ? -1 : 1;
  std::string axis = facing[0] == '-' ? facing.substr(1) : facing;
  int col = axis == "forward" ? 0 : axis == "closing" ? 1 : 2;
  return s * fcl.col(col);
}

// Frame from the annotated axes (in frame_link coordinates): f, c orthonormalised against f, l = f x c.
Eigen::Matrix3d canonical_axes(const Eigen::Vector3d& forward, const Eigen::Vector3d& closing) {
  Eigen::Vector3d f = forward.normalized();
  Eigen::Vector3d c = (closing - closing.dot(f) * f).normalized();
  Eigen::Matrix3d R;
  R << f, c, f.cross(c);
  return R;
}

struct Region {
  std::vector<Eigen::Vector3d> p, n;  // in frame_link coordinates
  std::vector<float> w;
};

Region select_region(const HandModel& m, const FkWorkspace& ws, int frame_link, const std::vector<int>& links,
                     const RegionSpec& spec, const Eigen::Matrix3d& fcl, int n_points, uint64_t seed) {
  Region r;
  auto samples = sample_surface(m, n_points, seed, false, links);
  Pose to_frame = ws.link[frame_link].inverse();
  Eigen::Vector3d dir = facing_dir(spec.facing, fcl);
  double lo = 1e300, hi = -1e300;
  for (auto& s : samples) {
    Pose T = to_frame * ws.link[s.link];
    r.p.push_back(T * s.p);
    r.n.push_back(T.R * s.n);
    double a = r.p.back().dot(fcl.col(0));
    lo = std::min(lo, a), hi = std::max(hi, a);
  }
  double a0 = lo + spec.along_lo * (hi - lo) - 1e-12, a1 = lo + spec.along_hi * (hi - lo) + 1e-12;
  double total = 0;
  for (size_t i = 0; i < r.p.size(); ++i) {
    double a = r.p[i].dot(fcl.col(0));
    double cosv = dir.norm() > 0 ? r.n[i].dot(dir) : 1.0;
    bool in = a >= a0 && a <= a1 && (dir.norm() == 0 || cosv >= spec.min_cos);
    float w = in ? float(std::clamp(cosv, 0.05, 1.0)) : 0.f;  // points facing the direction count more
    r.w.push_back(w);
    total += w;
  }
  if (total > 0)
    for (auto& w : r.w) w = float(w / total);
  return r;
}

// Velocity of point x (world) when dof i increases at unit rate.
Eigen::Vector3d dof_velocity(const HandModel& m, const FkWorkspace& ws, int link, int dof, const Eigen::Vector3d& x) {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  for (int k : m.links[link].movable_chain) {
    const Link& l = m.links[k];
    if (l.dof != dof) continue;
    v += l.mult * (l.type == JointType::Revolute ? ws.axis_world[k].cross(x - ws.origin_world[k]) : ws.axis_world[k]);
  }
  return v;
}

struct Resolved {
  const PartSpec* spec;
  std::vector<int> links, region_links;
  int frame_link;
  Eigen::Matrix3d axes;  // canonical axes in frame_link coordinates
};

// The annotated parts with their links looked up and checked (unknown or reused links, frame link, parallel axes);
// the wrist first.
std::vector<Resolved> resolve_parts(const HandModel& m, const Annotation& a) {
  auto link_of = [&](const PartSpec& p, const std::string& name, const std::string& field) {
    int k = m.link_index(name);
    if (k < 0)
      fail_input(p.where, field + ": unknown link '" + name + "' (not in " + m.source +
                              (m.has_virtual_wrist ? ", or one of its virtual wrist links, which are removed: the hand starts at link '" +
                                                         m.links[0].name + "')"
                                                   : ")"));
    return k;
  };

  std::vector<Resolved> res;
  std::map<int, std::string> owner;  // link -> slot name
  std::set<int> used_slots;
  for (const auto& p : a.parts) {
    Resolved r{&p, {}, {}, 0, {}};
    if (!used_slots.insert(p.slot).second) fail_input(p.where, "slot given twice");
    for (const auto& ln : p.links) {
      int k = link_of(p, ln, "links");
      if (owner.count(k)) fail_input(p.where, "links: link '" + ln + "' is already used by part " + owner[k]);
      owner[k] = slots()[p.slot].name;
      r.links.push_back(k);
    }
    r.frame_link = link_of(p, p.frame_link, "frame_link");
    // The frame link is one of the part's links or an ancestor of all of them (a tip without a link of its
    // own takes the distal link's frame).
    bool in_part = std::find(r.links.begin(), r.links.end(), r.frame_link) != r.links.end();
    if (!in_part && !std::all_of(r.links.begin(), r.links.end(), [&](int k) { return is_ancestor(m, r.frame_link, k); }))
      fail_input(p.where, "frame_link: '" + p.frame_link + "' is neither one of the part's links nor an ancestor of them");
    for (const auto& ln : p.region.links) r.region_links.push_back(link_of(p, ln, "region.links"));
    if (r.region_links.empty()) r.region_links = r.links;
    if (r.region_links.empty()) fail_input(p.where, "region.links: the part has no links, so its region needs links");
    double cosang = std::abs(p.forward.normalized().dot(p.closing.normalized()));
    if (cosang > 0.95)
      fail_input(p.where, "forward and closing axes are (nearly) parallel (angle " +
                              std::to_string(int(std::acos(std::min(cosang, 1.0)) * 180 / M_PI + 0.5)) + " deg)");
    r.axes = canonical_axes(p.forward, p.closing);
    res.push_back(r);
  }
  if (res.empty() || res[0].spec->slot != 0) fail_input(a.file.string(), "wrist: missing");
  return res;
}

// Kinematic order: every finger part hangs below the wrist; within a digit parts follow the chain.
void check_kinematic_order(const HandModel& m, const std::vector<Resolved>& res) {
  for (size_t i = 1; i < res.size(); ++i) {
    const PartSpec& p = *res[i].spec;
    if (!is_ancestor(m, res[0].frame_link, res[i].frame_link))
      fail_input(p.where, "links: not downstream of the wrist link '" + m.links[res[0].frame_link].name + "'");
    const PartSpec& prev = *res[i - 1].spec;
    bool shares_frame = res[i - 1].frame_link == res[i].frame_link && slots()[p.slot].type == PartType::Tip;
    if (i > 1 && slots()[prev.slot].digit == slots()[p.slot].digit &&
        !(is_ancestor(m, res[i - 1].frame_link, res[i].frame_link) && (res[i - 1].frame_link != res[i].frame_link || shares_frame)))
      fail_input(p.where, std::string("parts out of kinematic order: must be downstream of part ") + slots()[prev.slot].name);
  }
}

// The forward axes against the kinematics (open pose): down a finger each part's frame link sits beyond the
// previous one's, so a part's forward must point from its frame toward the next part's (and the last part's
// from the previous one's; cosine >= 0.58 on the shipped hands). Below, the wrist's.
void check_forward_axes(const HandModel& m, const FkWorkspace& ws, const std::vector<Resolved>& res) {
  auto origin = [&](const Resolved& r) { return ws.link[r.frame_link].t; };
  auto forward = [&](const Resolved& r) { return Eigen::Vector3d(ws.link[r.frame_link].R * r.axes.col(0)); };
  Eigen::Vector3d thumb_base = Eigen::Vector3d::Zero(), bases = Eigen::Vector3d::Zero();  // bases: the other digits'
  bool has_thumb = false;
  int n_bases = 0;
  for (size_t i = 1; i < res.size(); ++i) {
    const Digit digit = slots()[res[i].spec->slot].digit;
    const bool first = slots()[res[i - 1].spec->slot].digit != digit;  // res[0] is the wrist
    if (first && digit == Digit::Thumb) thumb_base = origin(res[i]), has_thumb = true;
    else if (first) bases += origin(res[i]), ++n_bases;
    // The segment this part spans: to the next part of its digit, or from the previous one for the last part.
    const Resolved* from = &res[i];
    const Resolved* to = nullptr;
    if (i + 1 < res.size() && slots()[res[i + 1].spec->slot].digit == digit) to = &res[i + 1];
    else if (!first) from = &res[i - 1], to = &res[i];
    if (!to) continue;
    const Eigen::Vector3d seg = origin(*to) - origin(*from);
    if (seg.norm() < 0.005) continue;  // frames (nearly) coincide: no direction to compare with
    const double cosv = forward(res[i]).dot(seg.normalized());
    if (cosv < 0.3)
      fail_input(res[i].spec->where,
                 "forward: should point down the finger, from " + m.links[from->frame_link].name + " toward " +
                     m.links[to->frame_link].name + ", but its cosine with that direction is " + strprintf("%.2f", cosv) +
                     (cosv < -0.5 ? " (flip its sign)" : " (is it the closing axis, or the axis of another link's frame?)"));
  }
  // The wrist's forward points from the thumb's base toward the other digits' bases: up the palm on a hand,
  // across it on a gripper (cosine >= 0.83 on the nine shipped hands). Without a thumb, from the palm's middle
  // (the centre of the wrist links' geometry box) toward the digits' bases.
  Eigen::AlignedBox3d palm;
  for (int k : res[0].links)
    for (const auto& v : m.links[size_t(k)].geometry().vertices) palm.extend(ws.link[size_t(k)] * v);
  if (n_bases > 0 && (has_thumb || !palm.isEmpty())) {
    const Eigen::Vector3d d = bases / n_bases - (has_thumb ? thumb_base : palm.center());
    const double cosv = d.norm() > 1e-6 ? forward(res[0]).dot(d.normalized()) : 1;
    if (cosv < 0.3)
      fail_input(res[0].spec->where, std::string("forward: should point from ") +
                                         (has_thumb ? "the thumb's base" : "the palm's middle") +
                                         " toward the other fingers' bases, but its cosine with that direction is " +
                                         strprintf("%.2f", cosv) + (cosv < -0.5 ? " (flip its sign)" : ""));
  }
}

// The graph's nodes: the annotated parts (FPA) or one node per link with geometry (no-FPA), each with the canonical
// axes of the annotated part that owns it.
std::vector<Resolved> graph_nodes(const HandModel& m, const FkWorkspace& ws, const std::vector<Resolved>& res,
                                  const FunctionalOptions& opt) {
  std::vector<Resolved> nodes;
  if (opt.fpa) {
    nodes = res;
  } else {
    for (size_t k = 0; k < m.links.size() && nodes.size() < size_t(kSlots); ++k) {
      if (m.links[k].visual.empty() && k != 0) continue;
      // Canonical axes of the annotated part that owns the link (or its nearest owned ancestor).
      Resolved n{res[0].spec, {int(k)}, {int(k)}, int(k), Eigen::Matrix3d::Identity()};
      for (int anc = int(k); anc >= 0; anc = m.links[anc].parent) {
        auto it = std::find_if(res.begin(), res.end(), [&](auto& r) {
          return std::find(r.links.begin(), r.links.end(), anc) != r.links.end();
        });
        if (it == res.end()) continue;
        Eigen::Matrix3d rel = (ws.link[k].inverse() * ws.link[it->frame_link]).R;
        n.axes = rel * it->axes;
        n.spec = it->spec;
        break;
      }
      nodes.push_back(n);
    }
  }
  return nodes;
}

// Graph: parent = part owning the nearest ancestor link; dofs = joints between the two; all-pairs hop counts.
void build_graph(const HandModel& m, FunctionalHand& fh) {
  std::map<int, int> link_part;
  for (size_t i = 0; i < fh.parts.size(); ++i)
    for (int k : fh.parts[i].links) link_part[k] = int(i);
  for (size_t i = 1; i < fh.parts.size(); ++i) {
    auto& part = fh.parts[i];
    part.parent = 0;
    for (int k = part.frame_link; k >= 0; k = m.links[k].parent) {
      auto it = link_part.find(k);
      if (it != link_part.end() && it->second != int(i)) {
        part.parent = it->second;
        break;
      }
      if (m.links[k].dof >= 0 && !m.links[k].mimic) part.dofs.insert(part.dofs.begin(), m.links[k].dof);
    }
    fh.edges.emplace_back(part.parent, int(i));
  }
  int P = int(fh.parts.size());
  fh.hops = Eigen::MatrixXi::Constant(P, P, -1);
  for (int s = 0; s < P; ++s) {
    std::queue<int> bfs;
    bfs.push(s);
    fh.hops(s, s) = 0;
    while (!bfs.empty()) {
      int u = bfs.front();
      bfs.pop();
      for (auto [x, y] : fh.edges)
        for (auto [from, to] : {std::pair{x, y}, std::pair{y, x}})
          if (from == u && fh.hops(s, to) < 0) fh.hops(s, to) = fh.hops(s, u) + 1, bfs.push(to);
    }
  }
}

// Closing rule per dof, from the annotated closing axes (independent of the ablation switches); a part whose closing
// axis disagrees with the others the joint moves, or with the palm side, is an error naming it.
void derive_closing_rule(const HandModel& m, const FkWorkspace& ws, const std::vector<Resolved>& res,
                         const FunctionalOptions& opt, FunctionalHand& fh) {
  fh.roles.assign(m.dof(), JointRole{});
  Eigen::Vector3d palm_closing = ws.link[res[0].frame_link].R * res[0].axes.col(1);
  std::set<const PartSpec*> palm_checked;  // parts that decided a closing joint
  std::vector<const PartSpec*> away;       // ... of them, those closing away from the palm side
  for (int d = 0; d < m.dof(); ++d) {
    // Parts moved by d, nearest first (the topological order of links follows the chain).
    std::vector<std::pair<int, const Resolved*>> moved;
    for (const auto& r : res)
      for (int k : m.links[r.frame_link].movable_chain)
        if (m.links[k].dof == d) { moved.push_back({r.frame_link, &r}); break; }
    if (moved.empty()) continue;
    std::sort(moved.begin(), moved.end(), [](auto& x, auto& y) { return x.first < y.first; });
    auto motion = [&](const Resolved& r, Eigen::Vector3d& v, Eigen::Vector3d& c, Eigen::Vector3d& l) {
      Region reg = select_region(m, ws, r.frame_link, r.region_links, r.spec->region, r.axes, 64, 11);
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (size_t k = 0; k < reg.p.size(); ++k) centroid += double(reg.w[k]) * reg.p[k];
      Eigen::Vector3d x = ws.link[r.frame_link] * centroid;
      v = dof_velocity(m, ws, r.frame_link, d, x);
      c = ws.link[r.frame_link].R * r.axes.col(1);
      l = ws.link[r.frame_link].R * r.axes.col(2);
    };
    Eigen::Vector3d v, c, l;
    const Resolved& own = *moved.front().second;
    motion(own, v, c, l);
    JointRole& role = fh.roles[d];
    role.part = opt.fpa ? fh.slot_part[own.spec->slot] : -1;
    // Abduction (motion mostly lateral) and twist (axis along the part) joints stay put when the hand closes.
    Eigen::Vector3d f = c.cross(l), axis = Eigen::Vector3d::Zero();
    for (int k : m.links[own.frame_link].movable_chain)
      if (m.links[k].dof == d) axis = ws.axis_world[k];
    bool twist = m.links[own.frame_link].type == JointType::Revolute && std::abs(axis.dot(f)) > 0.7;
    if (v.norm() < 1e-9 || twist || std::abs(v.dot(l)) > std::abs(v.dot(c))) continue;
    role.abduction = false;
    role.closing_sign = v.dot(c) > 0 ? 1 : -1;
    // Each part the joint moves along its closing axis votes for the joint's closing sign. A part against the
    // majority has the wrong sign; in a tie, the one whose closing points further from the palm side.
    struct Vote {
      const Resolved* part;
      int sign;
      double palm_cos;
    };
    std::vector<Vote> votes{{&own, role.closing_sign, c.dot(palm_closing)}};
    for (size_t j = 1; j < moved.size(); ++j) {
      Eigen::Vector3d vj, cj, lj;
      motion(*moved[j].second, vj, cj, lj);
      if (std::abs(vj.dot(cj)) > 0.5 * vj.norm()) votes.push_back({moved[j].second, vj.dot(cj) > 0 ? 1 : -1, cj.dot(palm_closing)});
    }
    int sum = 0;
    for (const auto& vote : votes) sum += vote.sign;
    if (std::abs(sum) != int(votes.size())) {
      int majority = sum > 0 ? 1 : -1;
      if (sum == 0) {
        const auto best = std::max_element(votes.begin(), votes.end(), [](auto& x, auto& y) { return x.palm_cos < y.palm_cos; });
        majority = best->sign;
      }
      const auto wrong = std::find_if(votes.begin(), votes.end(), [&](auto& x) { return x.sign != majority; });
      fail_input(wrong->part->spec->where,
                 std::string("closing: joint '") + m.dof_names[d] + "' moves this part against its closing axis but " +
                     std::to_string(std::count_if(votes.begin(), votes.end(), [&](auto& x) { return x.sign == majority; })) +
                     " other part(s) of the finger along theirs; flip its sign");
    }
    palm_checked.insert(own.spec);
    if (c.dot(palm_closing) < -0.5 && std::find(away.begin(), away.end(), own.spec) == away.end()) away.push_back(own.spec);
  }
  // Finger parts that close away from the palm side: the wrist's closing is wrong when most do, else theirs.
  if (!away.empty()) {
    if (away.size() >= 2 && 2 * away.size() >= palm_checked.size())
      fail_input(res[0].spec->where, "closing: " + std::to_string(away.size()) + " of the " +
                                         std::to_string(palm_checked.size()) +
                                         " finger parts that close point away from this palm side; flip the wrist's closing");
    fail_input(away.front()->where, "closing: points away from the palm (closing of the wrist part); flip its sign");
  }
}

}  // namespace

FunctionalHand build_functional(const HandModel& m, const Annotation& a, const FunctionalOptions& opt) {
  FunctionalHand fh;
  fh.hand = a.hand;
  fh.right_handed = a.right_handed;
  fh.options = opt;
  fh.slot_part.fill(-1);
  fh.q_canon = m.clamp(Eigen::VectorXd::Zero(m.dof()));
  FkWorkspace ws(m);
  forward_kinematics(m, Pose::identity(), fh.q_canon, ws);

  const std::vector<Resolved> res = resolve_parts(m, a);
  check_kinematic_order(m, res);
  check_forward_axes(m, ws, res);
  // The parts: each node's interaction region, canonical frame and cloud in that frame.
  const std::vector<Resolved> nodes = graph_nodes(m, ws, res, opt);
  for (size_t i = 0; i < nodes.size(); ++i) {
    const Resolved& r = nodes[i];
    FunctionalPart part;
    part.slot = opt.fpa ? r.spec->slot : int(i);
    const SlotInfo& si = slots()[r.spec->slot];
    part.name = opt.fpa ? si.name : m.links[r.frame_link].name;
    part.type = si.type;
    part.digit = si.digit;
    part.links = r.links;
    part.frame_link = r.frame_link;
    RegionSpec spec = r.spec->region;
    if (!opt.fpa) spec = RegionSpec{{}, "any", -1, 0, 1};  // whole-link surfaces
    Region reg = select_region(m, ws, r.frame_link, opt.fpa ? r.region_links : r.links, spec, r.axes,
                               opt.cloud_points, opt.seed + 7919 * i);
    double wsum = 0;
    for (float w : reg.w) wsum += w;
    if (reg.p.empty() || wsum <= 0)
      fail_input(r.spec->where, reg.p.empty() ? "region: its links have no geometry (set region.links)"
                                              : "region: selects no surface points (loosen facing/min_cos/along)");
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < reg.p.size(); ++k) centroid += double(reg.w[k]) * reg.p[k];
    part.local.R = opt.cfa ? r.axes : Eigen::Matrix3d::Identity();
    part.local.t = centroid;
    part.closing_link = r.axes.col(1);
    Pose inv = part.local.inverse();
    for (size_t k = 0; k < reg.p.size(); ++k) {
      part.cloud.push_back(inv * reg.p[k]);
      part.normals.push_back(inv.R * reg.n[k]);
      part.extents = part.extents.cwiseMax(part.cloud.back().cwiseAbs());
    }
    part.region_weight = reg.w;
    if (!opt.fpa) part.type = PartType::Wrist, part.digit = Digit::Wrist;  // generic labels
    fh.parts.push_back(std::move(part));
    if (opt.fpa) fh.slot_part[fh.parts.back().slot] = int(i);
    else fh.slot_part[i] = int(i);
  }
  build_graph(m, fh);
  derive_closing_rule(m, ws, res, opt, fh);
  return fh;
}

Eigen::MatrixXf FunctionalHand::node_attributes(const HandModel& m) const {
  Eigen::MatrixXf A = Eigen::MatrixXf::Zero(kSlots, kNodeAttr);
  // Right hands are described in the left-hand convention: a rotation axis in part coordinates (a_f, a_c, a_l) becomes (-a_f, -a_c, a_l).
  Eigen::Vector3d axis_flip = right_handed ? Eigen::Vector3d(-1, -1, 1) : Eigen::Vector3d(1, 1, 1);
  FkWorkspace ws(m);
  forward_kinematics(m, Pose::identity(), q_canon, ws);
  for (int s = 0; s < kSlots; ++s) {
    int pi = slot_part[s];
    if (pi < 0) continue;
    const FunctionalPart& p = parts[pi];
    if (options.fpa) {
      A(s, int(p.type)) = 1;
      A(s, kPartTypes + int(p.digit)) = 1;
    } else if (pi == 0) {
      A(s, 0) = 1;  // only the root is distinguished without FPA
    }
    A.block<1, 3>(s, 12) = (p.extents).cast<float>().transpose();
    for (int j = 0; j < 2 && j < int(p.dofs.size()); ++j) {
      int d = p.dofs[p.dofs.size() - 1 - j];  // the part's own joint first
      int link = -1;
      for (size_t k = 0; k < m.links.size(); ++k)
        if (m.links[k].dof == d && !m.links[k].mimic) link = int(k);
      Eigen::Vector3d axis_part = (ws.link[p.frame_link] * p.local).R.transpose() * ws.axis_world[link];
      A.block<1, 3>(s, 15 + 6 * j) = axis_part.cwiseProduct(axis_flip).cast<float>().transpose();
      A(s, 18 + 6 * j) = float(m.lower[d]);
      A(s, 19 + 6 * j) = float(m.upper[d]);
      A(s, 20 + 6 * j) = 1;
    }
  }
  return A;
}

void part_poses(const FunctionalHand& fh, const FkWorkspace& ws, std::vector<Pose>& out) {
  out.resize(fh.parts.size());
  for (size_t i = 0; i < fh.parts.size(); ++i) out[i] = ws.link[fh.parts[i].frame_link] * fh.parts[i].local;
}

Pose mirror_lateral(const Pose& rel) {
  // S = diag(1, 1, -1) in wrist coordinates (forward, closing, lateral): t' = S t, R' = S R S.
  Pose out = rel;
  out.t.z() = -out.t.z();
  out.R.row(2) *= -1;
  out.R.col(2) *= -1;
  return out;
}

void wrist_relative(const FunctionalHand& fh, const std::vector<Pose>& world, std::vector<Pose>& out) {
  out.resize(world.size());
  Pose inv = world[0].inverse();
  for (size_t i = 0; i < world.size(); ++i) {
    out[i] = inv * world[i];
    if (fh.right_handed) out[i] = mirror_lateral(out[i]);
  }
}

Eigen::VectorXd sample_reference_config(const HandModel& m, std::mt19937_64& rng) {
  Eigen::VectorXd q(m.dof());
  for (int i = 0; i < m.dof(); ++i) {
    double p = 0.65 + 0.2 * uniform01(rng);
    q[i] = m.lower[i] * p + m.upper[i] * (1 - p);
  }
  return q;
}

HandModel scale_fingers(const HandModel& m, const FunctionalHand& fh, double s) {
  HandModel out = m;
  FkWorkspace ws(m);
  forward_kinematics(m, Pose::identity(), fh.q_canon, ws);
  // Forward axis (in each link's own frame) of the finger part that owns it or its nearest ancestor.
  std::vector<Eigen::Vector3d> fwd(m.links.size(), Eigen::Vector3d::Zero());
  std::vector<int> owner(m.links.size(), -1);
  for (size_t i = 0; i < fh.parts.size(); ++i)
    for (int k : fh.parts[i].links) owner[k] = int(i);
  for (size_t k = 1; k < m.links.size(); ++k) {
    int o = owner[k];
    if (o < 0 && owner[m.links[k].parent] != 0) o = owner[m.links[k].parent];
    owner[k] = o;
    if (o <= 0) continue;  // palm or unannotated palm attachment: unchanged
    const FunctionalPart& p = fh.parts[o];
    fwd[k] = (ws.link[k].R.transpose() * ws.link[p.frame_link].R * p.local.R.col(0)).normalized();
  }
  auto stretch = [s](const Eigen::Vector3d& f, const Eigen::Vector3d& x) { return x + (s - 1) * f.dot(x) * f; };
  for (size_t k = 0; k < m.links.size(); ++k) {
    if (fwd[k].norm() == 0) continue;
    for (auto& v : out.links[k].visual.vertices) v = stretch(fwd[k], v);
    for (auto& v : out.links[k].collision.vertices) v = stretch(fwd[k], v);
  }
  for (size_t k = 1; k < m.links.size(); ++k) {
    int parent = m.links[k].parent;
    if (fwd[parent].norm() > 0) out.links[k].origin.t = stretch(fwd[parent], m.links[k].origin.t);
  }
  out.name = m.name + "_x" + std::to_string(s).substr(0, 4);
  return out;
}

double max_frame_orthonormality_error(const FunctionalHand& fh, const FkWorkspace& ws) {
  std::vector<Pose> poses;
  part_poses(fh, ws, poses);
  double err = 0;
  for (auto& p : poses) {
    err = std::max(err, (p.R.transpose() * p.R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff());
    err = std::max(err, std::abs(p.R.determinant() - 1));
  }
  return err;
}

}  // namespace funco
