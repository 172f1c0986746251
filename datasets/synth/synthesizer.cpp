#include "datasets/synth/synthesizer.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <ctime>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "datasets/synth/self_collision.hpp"
#include "models/hand/surface_depth.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/parallel.hpp"

namespace funco::synth {
namespace {

double thread_cpu() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

void check(bool ok, const std::string& what) {
  if (!ok) fail_input("SynthOptions", what);
}

}  // namespace

void SynthOptions::validate() const {
  check(palm_distance_min >= 0 && palm_distance_max >= palm_distance_min && palm_distance_max < 0.2,
        "palm distance range must satisfy 0 <= min <= max < 0.2 m");
  check(approach_tilt >= 0 && approach_tilt < 1.6, "approach_tilt must be in [0, pi/2)");
  check(abduction_spread >= 0 && abduction_spread <= 1, "abduction_spread must be in [0, 1]");
  check(open_jitter >= 0 && open_jitter <= 1, "open_jitter must be in [0, 1]");
  check(max_backoff >= 0, "max_backoff must be >= 0");
  check(close_steps >= 1 && close_steps <= 10000, "close_steps must be in [1, 10000]");
  check(touch_distance >= 0, "touch_distance must be >= 0");
  check(refine_iterations >= 0 && refine_iterations <= 100000, "refine_iterations must be in [0, 100000]");
  check(lm_lambda > 0, "lm_lambda must be > 0");
  check(max_step_translation > 0 && max_step_rotation > 0 && max_step_joint > 0, "max step sizes must be > 0");
  check(max_penetration >= 0 && start_penetration >= 0, "penetration thresholds must be >= 0");
  check(sim_open_fraction >= 0 && sim_open_fraction <= 1, "sim_open_fraction must be in [0, 1]");
  check(contact_distance > 0, "contact_distance must be > 0");
  check(min_fingers >= 0, "min_fingers must be >= 0");
  check(min_opposition >= -1 && min_opposition <= 1, "min_opposition must be in [-1, 1]");
  check(max_palm_distance > 0, "max_palm_distance must be > 0");
  check(sample_spacing > 0 && min_samples_per_link >= 1 && max_samples_per_link >= min_samples_per_link &&
            max_samples_per_link <= 100000,
        "sample spacing must be > 0 and 1 <= min_samples_per_link <= max_samples_per_link <= 100000");
  check(check_penetration >= 0, "check_penetration must be >= 0");
  check(max_attempts_per_grasp >= 1 && max_attempts_per_grasp <= 100000, "max_attempts_per_grasp must be in [1, 100000]");
  const EnergyWeights& w = weights;
  check(w.contact >= 0 && w.palm_weight >= 0 && w.force_closure >= 0 && w.penetration >= 0 && w.self >= 0 && w.link_self >= 0 && w.limit >= 0,
        "energy weights must be >= 0");
  check(w.length_unit > 0 && w.self_distance >= 0, "length_unit must be > 0 and self_distance >= 0");
}

void SynthStats::add(const SynthStats& o) {
  attempts += o.attempts, accepted += o.accepted, rejected_approach += o.rejected_approach;
  rejected_penetration += o.rejected_penetration, rejected_start += o.rejected_start, rejected_self += o.rejected_self;
  rejected_no_contact += o.rejected_no_contact, rejected_opposition += o.rejected_opposition, rejected_palm += o.rejected_palm, cpu_seconds += o.cpu_seconds;
}

uint64_t GraspSynthesizer::attempt_seed(uint64_t seed, uint64_t i) { return splitmix64(splitmix64(seed) ^ (i + 1)) >> 1; }

struct GraspSynthesizer::Impl {
  // Identifies this synthesiser's thread-local workspaces: an address could be reused by a later synthesiser
  // of another hand, whose workspace would then have the wrong sizes.
  uint64_t id = next_id();
  static uint64_t next_id() {
    static std::atomic<uint64_t> n{0};
    return ++n;
  }
  std::unique_ptr<GraspEnergy> energy;
  std::unique_ptr<SelfCollision> self;
  std::vector<int> link_digit;             // digit of the part a link belongs to (0 = palm / unassigned)
  std::vector<std::vector<int>> moved_by;  // per dof: links the joint moves
  std::vector<int> closing;                // closing dofs
  Eigen::VectorXd open_q, close_q;         // per dof: open / closing limit (= mid for others)
  Eigen::Vector3d palm_point, approach;    // root frame, at the open configuration
  std::unique_ptr<SurfaceDepth> depth;     // the final penetration check
};

GraspSynthesizer::GraspSynthesizer(const HandModel& m, const FunctionalHand& fh, const object::ObjectModel& obj,
                                   SynthOptions opt)
    : model_(m), fh_(fh), object_(obj), opt_(opt), impl_(std::make_unique<Impl>()) {
  opt_.validate();
  if (int(fh.roles.size()) != m.dof())
    fail_input("GraspSynthesizer", "functional hand '" + fh.hand + "' has " + std::to_string(fh.roles.size()) + " joint roles, model has " +
                                       std::to_string(m.dof()) + " joints");
  if (obj.samples.size() == 0) fail_input("GraspSynthesizer", "object '" + obj.name + "' has no surface samples");
  Impl& I = *impl_;
  const size_t L = m.links.size();
  // Hand samples: the simulator's rule (collision mesh, else visual; ceil(area / spacing²) clamped).
  std::vector<SurfaceSample> samples;
  for (size_t li = 0; li < L; ++li) {
    auto s = link_contact_samples(m, int(li), opt_.sample_spacing, opt_.min_samples_per_link, opt_.max_samples_per_link,
                                  opt_.sample_seed);
    samples.insert(samples.end(), s.begin(), s.end());
  }
  // The final penetration check is the validity rule's measure (the coarse samples miss edges poking between them).
  I.depth = std::make_unique<SurfaceDepth>(m, obj.mesh, [&obj](const Eigen::Vector3d& p) { return obj.sdf.sdf(p); });
  I.energy = std::make_unique<GraspEnergy>(m, fh, obj.sdf, obj.mass.com, obj.scale, std::move(samples), opt_.weights);
  int fingers = 0;
  for (auto& c : I.energy->contacts()) fingers += c.digit != 0;
  if (fingers < 1) fail_input("GraspSynthesizer", "hand '" + fh.hand + "' has no finger part with an interaction region");
  // Digit per link: its own part, else the nearest ancestor's.
  I.link_digit.assign(L, -1);
  for (auto& part : fh.parts)
    for (int li : part.links) I.link_digit[size_t(li)] = int(part.digit);
  for (size_t li = 0; li < L; ++li)
    if (I.link_digit[li] < 0) I.link_digit[li] = m.links[li].parent >= 0 ? I.link_digit[size_t(m.links[li].parent)] : 0;
  I.moved_by.assign(size_t(m.dof()), {});
  for (size_t li = 0; li < L; ++li)
    for (int a : m.links[li].movable_chain)
      if (m.links[size_t(a)].dof >= 0) {
        auto& v = I.moved_by[size_t(m.links[size_t(a)].dof)];
        if (v.empty() || v.back() != int(li)) v.push_back(int(li));
      }
  I.open_q = m.mid();
  I.close_q = m.mid();
  for (int d = 0; d < m.dof(); ++d) {
    const JointRole& r = fh.roles[size_t(d)];
    if (r.holds()) continue;
    I.closing.push_back(d);
    I.open_q[d] = r.closing_sign > 0 ? m.lower[d] : m.upper[d];
    I.close_q[d] = r.closing_sign > 0 ? m.upper[d] : m.lower[d];
  }
  // Approach axis: the wrist part's closing axis (the palm faces the object along it), at the open hand.
  FkWorkspace ws(m);
  forward_kinematics(m, Pose::identity(), I.open_q, ws);
  const FunctionalPart& wrist = fh.parts.at(0);
  Pose P = ws.link[size_t(wrist.frame_link)] * wrist.local;
  I.palm_point = P.t;
  I.approach = P.R.col(1).normalized();
  for (auto& c : I.energy->contacts())
    if (c.digit == 0) I.palm_point = ws.link[size_t(c.link)] * c.p;
  // Reference configurations: the open hand with abduction at the middle and at both sampled extremes, and
  // the annotation's canonical one; link pairs overlapping there are intrinsic (coarse collision meshes).
  std::vector<Eigen::VectorXd> refs{I.open_q, fh.q_canon};
  for (double side : {-0.5, 0.5}) {
    Eigen::VectorXd q = I.open_q;
    for (int d = 0; d < m.dof(); ++d)
      if (std::find(I.closing.begin(), I.closing.end(), d) == I.closing.end())
        q[d] = m.mid()[d] + side * opt_.abduction_spread * (m.upper[d] - m.lower[d]);
    refs.push_back(q);
  }
  if (opt_.weights.link_self > 0) {
    auto caps = fit_capsules(m);
    // Open references only: the canonical grasp may bring fingertips together, which is what the term is for.
    auto pairs = capsule_pairs(m, caps, {refs[0], refs[2], refs[3]});
    I.energy->set_link_pairs(std::move(caps), std::move(pairs));
  }
  if (opt_.self_collision) I.self = std::make_unique<SelfCollision>(m, refs);
}

GraspSynthesizer::~GraspSynthesizer() = default;

const GraspEnergy& GraspSynthesizer::energy() const { return *impl_->energy; }

EnergyWorkspace& GraspSynthesizer::thread_workspace() const {
  thread_local std::unique_ptr<EnergyWorkspace> tl_ws;
  thread_local uint64_t tl_owner = 0;
  if (!tl_ws || tl_owner != impl_->id) tl_ws = std::make_unique<EnergyWorkspace>(impl_->energy->workspace()), tl_owner = impl_->id;
  return *tl_ws;
}

// Levenberg-Marquardt on the energy from (T, q), steps bounded per iteration; returns the final energy.
double GraspSynthesizer::lm_refine(Pose& T, Eigen::VectorXd& q, EnergyWorkspace& ws,
                                   const std::vector<Overlap>* overlaps) const {
  const GraspEnergy& E = *impl_->energy;
  const int N = E.dims();
  thread_local Eigen::MatrixXd A;
  thread_local Eigen::VectorXd grad, delta, qt;
  thread_local Eigen::LDLT<Eigen::MatrixXd> ldlt;
  A.resize(N, N), grad.resize(N), delta.resize(N);
  double e = E.evaluate(T, q, ws, true, overlaps);
  double lambda = opt_.lm_lambda;
  for (int it = 0; it < opt_.refine_iterations; ++it) {
    auto Jr = ws.J.topRows(ws.rows);
    A.noalias() = Jr.transpose() * Jr;
    grad.noalias() = Jr.transpose() * ws.r.head(ws.rows);
    bool accepted = false;
    while (!accepted && lambda < 1e8) {
      Eigen::MatrixXd& H = A;  // damp the diagonal in place, undone below
      Eigen::VectorXd diag = H.diagonal();
      H.diagonal() += lambda * (diag.array() + 1e-9).matrix();
      ldlt.compute(H);
      delta = -ldlt.solve(grad);
      H.diagonal() = diag;
      double st = delta.head<3>().norm() / opt_.max_step_translation;
      double sr = delta.segment<3>(3).norm() / opt_.max_step_rotation;
      double sq = delta.tail(N - 6).size() ? delta.tail(N - 6).cwiseAbs().maxCoeff() / opt_.max_step_joint : 0;
      double s = std::max({st, sr, sq, 1.0});
      delta /= s;
      Pose Tt = T;
      qt = q;
      apply_step(delta, Tt, qt);
      double et = E.evaluate(Tt, qt, ws, false, overlaps);
      if (et < e) {
        T = Tt, q = qt, accepted = true;
        lambda = std::max(lambda * 0.3, 1e-7);
      } else {
        lambda *= 5;
      }
    }
    if (!accepted) break;
    e = E.evaluate(T, q, ws, true, overlaps);
  }
  return e;
}

namespace {

// Adds to `active` the deepest of `found`, no two of one link and side within `spacing` of each other (or of a point
// already active), at most `limit` of them: enough to hold a region of overlap back, few enough for a small LM.
void add_overlaps(std::vector<Overlap> found, std::vector<Overlap>& active, double spacing, size_t limit) {
  std::sort(found.begin(), found.end(), [](const Overlap& a, const Overlap& b) { return a.depth > b.depth; });
  size_t added = 0;
  for (const Overlap& o : found) {
    if (added == limit) break;
    const bool near = std::any_of(active.begin(), active.end(), [&](const Overlap& a) {
      return a.link == o.link && a.object_side == o.object_side &&
             (o.object_side ? (a.object_point - o.object_point) : (a.link_point - o.link_point)).norm() < spacing;
    });
    if (!near) active.push_back(o), ++added;
  }
}

}  // namespace

grasps::GraspRecord GraspSynthesizer::refine(const grasps::GraspRecord& r, int surface_rounds, double surface_tolerance) const {
  if (r.q.size() != model_.dof())
    fail_input("GraspSynthesizer::refine", "q has " + std::to_string(r.q.size()) + " values, hand '" + model_.name + "' has " + std::to_string(model_.dof()));
  EnergyWorkspace& ws = thread_workspace();
  Pose T = Pose::from(r.T_w);
  Eigen::VectorXd q = model_.clamp(r.q);
  lm_refine(T, q, ws);
  std::vector<Overlap> active;
  for (int round = 0; round < surface_rounds; ++round) {
    auto found = impl_->depth->overlaps(T, q, surface_tolerance);
    if (found.empty()) break;
    add_overlaps(std::move(found), active, 0.002, 256);
    lm_refine(T, q, ws, &active);
  }
  grasps::GraspRecord out = r;
  out.T_w = T.iso();
  out.q = model_.clamp(q);
  out.score = impl_->energy->evaluate(T, out.q, ws, false);
  return out;
}

namespace {

// The closest approach of the hand's surface samples to the object at (T, q), per link (link_min) and overall.
struct Sweep {
  const HandModel& m;
  const object::ObjectModel& object;
  const std::vector<SurfaceSample>& samples;
  FkWorkspace& fk;
  std::vector<double>& link_min;
  double operator()(const Pose& T, const Eigen::VectorXd& q) const {
    forward_kinematics(m, T, q, fk);
    std::fill(link_min.begin(), link_min.end(), INFINITY);
    double lo = INFINITY;
    for (const auto& s : samples) {
      double v = object.sdf.sdf(fk.link[size_t(s.link)] * s.p);
      link_min[size_t(s.link)] = std::min(link_min[size_t(s.link)], v);
      lo = std::min(lo, v);
    }
    return lo;
  }
};

struct Approach {
  Pose T;
  Eigen::VectorXd q;
  Eigen::Vector3d dir;  // the approach direction (toward the object)
};

// A surface point and its outward normal, a tilt, a roll and a palm distance; the hand open (closing joints near
// their open limits, abduction joints in the central range).
Approach sample_approach(const GraspSynthesizer::Impl& I, const HandModel& m, const object::ObjectModel& object,
                         const SynthOptions& opt, std::mt19937_64& rng) {
  auto U = [&] { return uniform01(rng); };
  const size_t k = size_t(rng() % object.samples.size());
  Eigen::Vector3d p(object.samples.points[3 * k], object.samples.points[3 * k + 1], object.samples.points[3 * k + 2]);
  Eigen::Vector3d n(object.samples.normals[3 * k], object.samples.normals[3 * k + 1], object.samples.normals[3 * k + 2]);
  if (!(n.norm() > 0.5)) n = (p - object.mass.com).normalized();
  n.normalize();
  Eigen::Vector3d u = n.unitOrthogonal();
  u = Eigen::AngleAxisd(2 * M_PI * U(), n) * u;
  Eigen::Vector3d dir = Eigen::AngleAxisd(opt.approach_tilt * std::sqrt(U()), u) * (-n);
  Eigen::Matrix3d R = Eigen::AngleAxisd(2 * M_PI * U(), dir).toRotationMatrix() *
                      Eigen::Quaterniond::FromTwoVectors(I.approach, dir).toRotationMatrix();
  double dist = opt.palm_distance_min + (opt.palm_distance_max - opt.palm_distance_min) * U();
  Eigen::VectorXd q = I.open_q;
  for (int d = 0; d < m.dof(); ++d) {
    if (std::find(I.closing.begin(), I.closing.end(), d) != I.closing.end())
      q[d] = I.open_q[d] + opt.open_jitter * U() * (I.close_q[d] - I.open_q[d]);
    else
      q[d] = m.mid()[d] + (U() - 0.5) * opt.abduction_spread * (m.upper[d] - m.lower[d]);
  }
  return {Pose{R, p - dir * dist - R * I.palm_point}, q, dir};
}

// Moves T back against `dir` in 2 mm steps until the hand at q is free of the object, at most max_backoff;
// false when it is still inside there.
bool back_off_until_free(Pose& T, const Eigen::VectorXd& q, const Eigen::Vector3d& dir, const Sweep& sweep,
                         double max_backoff) {
  for (double backed = 0; sweep(T, q) < 0; backed += 0.002) {
    if (backed >= max_backoff) return false;
    T.t -= dir * 0.002;
  }
  return true;
}

// Every closing joint steps toward its closing limit until the links it moves touch the object.
void close_until_touch(const GraspSynthesizer::Impl& I, const HandModel& m, const SynthOptions& opt, const Pose& T,
                       Eigen::VectorXd& q, const Sweep& sweep) {
  const GraspEnergy& E = *I.energy;
  const size_t L = m.links.size();
  thread_local std::vector<char> active, link_hit;
  active.assign(size_t(m.dof()), 0);
  link_hit.assign(L, 0);
  for (int d : I.closing) active[size_t(d)] = 1;
  for (int step = 0; step < 2 * opt.close_steps; ++step) {
    bool any = false;
    for (int d : I.closing) {
      if (!active[size_t(d)]) continue;
      double inc = (I.close_q[d] - I.open_q[d]) / opt.close_steps;
      double next = q[d] + inc;
      if ((inc > 0 && next >= I.close_q[d]) || (inc < 0 && next <= I.close_q[d])) next = I.close_q[d], active[size_t(d)] = 0;
      q[d] = next;
      any = true;
    }
    if (!any) break;
    sweep(T, q);
    // Links whose capsule proxies now overlap another branch's: their joints stop too (fingers do not
    // pass through each other while closing; refinement cannot untangle a crossing).
    std::fill(link_hit.begin(), link_hit.end(), 0);
    for (auto [i, j] : E.link_pairs()) {
      const Capsule &A = E.capsules()[size_t(i)], &B = E.capsules()[size_t(j)];
      const Pose &Pa = sweep.fk.link[size_t(A.link)], &Pb = sweep.fk.link[size_t(B.link)];
      double s, t;
      if (segment_closest(Pa * A.a, Pa * A.b, Pb * B.a, Pb * B.b, s, t) < A.radius + B.radius)
        link_hit[size_t(A.link)] = link_hit[size_t(B.link)] = 1;
    }
    for (int d : I.closing) {
      if (!active[size_t(d)] && q[d] != I.close_q[d]) continue;
      double lo = INFINITY;
      bool hit = false;
      for (int li : I.moved_by[size_t(d)]) lo = std::min(lo, sweep.link_min[size_t(li)]), hit = hit || link_hit[size_t(li)];
      if ((lo < opt.touch_distance || hit) && active[size_t(d)]) {
        if (lo < 0 || hit) q[d] -= (I.close_q[d] - I.open_q[d]) / opt.close_steps;
        active[size_t(d)] = 0;
      }
    }
  }
}

// Why a refined candidate is rejected (its SynthStats counter), or nullptr when it is kept.
int SynthStats::*rejection(const GraspSynthesizer::Impl& I, const HandModel& m, const object::ObjectModel& object,
                           const SynthOptions& opt, const Pose& T, const Eigen::VectorXd& q, const Sweep& sweep) {
  const auto& samples = I.energy->samples();
  const size_t L = m.links.size();
  if (-sweep(T, q) > opt.max_penetration) return &SynthStats::rejected_penetration;
  if (I.depth->measure(T, q, {}, opt.check_penetration).depth > opt.check_penetration)
    return &SynthStats::rejected_penetration;
  int touching = 0;
  double palm = INFINITY;
  for (int digit = 0; digit < kDigits; ++digit) {
    double lo = INFINITY;
    for (size_t li = 0; li < L; ++li)
      if (I.link_digit[li] == digit) lo = std::min(lo, sweep.link_min[li]);
    if (digit == 0) palm = lo;
    else touching += lo < opt.contact_distance;
  }
  if (touching < opt.min_fingers) return &SynthStats::rejected_no_contact;
  if (opt.min_opposition > -1) {
    // Object normals at each touching digit's (and the palm's) closest sample: some pair must oppose.
    thread_local std::vector<double> best;
    thread_local std::vector<Eigen::Vector3d> where;
    best.assign(kDigits, INFINITY);
    where.assign(kDigits, Eigen::Vector3d::Zero());
    for (const auto& s : samples) {
      Eigen::Vector3d y = sweep.fk.link[size_t(s.link)] * s.p;
      int dg = I.link_digit[size_t(s.link)];
      double v = object.sdf.sdf(y);
      if (v < best[size_t(dg)]) best[size_t(dg)] = v, where[size_t(dg)] = y;
    }
    double lowest = 1;
    Eigen::Vector3d g1, g2;
    for (int a = 0; a < kDigits; ++a)
      for (int b = a + 1; b < kDigits; ++b) {
        if (best[size_t(a)] > opt.contact_distance || best[size_t(b)] > opt.contact_distance) continue;
        object.sdf.sdf_and_smooth_grad(where[size_t(a)], g1);
        object.sdf.sdf_and_smooth_grad(where[size_t(b)], g2);
        lowest = std::min(lowest, g1.normalized().dot(g2.normalized()));
      }
    if (lowest > -opt.min_opposition) return &SynthStats::rejected_opposition;
  }
  if (palm > opt.max_palm_distance) return &SynthStats::rejected_palm;
  if (I.self && I.self->collides(sweep.fk.link)) return &SynthStats::rejected_self;
  {
    Eigen::VectorXd outer = q;
    for (int d : I.closing) outer[d] = q[d] + opt.sim_open_fraction * (I.open_q[d] - q[d]);
    if (-sweep(T, outer) > opt.start_penetration) return &SynthStats::rejected_start;
  }
  return nullptr;
}

}  // namespace

std::optional<grasps::GraspRecord> GraspSynthesizer::candidate(uint64_t seed, SynthStats* stats) const {
  const double cpu0 = thread_cpu();
  SynthStats st;
  st.attempts = 1;
  auto finish = [&](int SynthStats::*counter) {
    if (counter) ++(st.*counter);
    st.cpu_seconds = thread_cpu() - cpu0;
    if (stats) stats->add(st);
  };
  const Impl& I = *impl_;
  const GraspEnergy& E = *I.energy;
  std::mt19937_64 rng(seed);
  Approach a = sample_approach(I, model_, object_, opt_, rng);
  Pose T = a.T;
  Eigen::VectorXd q = a.q;
  EnergyWorkspace& ws = thread_workspace();
  thread_local std::vector<double> link_min;
  link_min.assign(model_.links.size(), INFINITY);
  const Sweep sweep{model_, object_, E.samples(), ws.fk, link_min};
  if (!back_off_until_free(T, q, a.dir, sweep, opt_.max_backoff)) return finish(&SynthStats::rejected_approach), std::nullopt;
  close_until_touch(I, model_, opt_, T, q, sweep);
  double e = lm_refine(T, q, ws);
  q = model_.clamp(q);
  e = E.evaluate(T, q, ws, false);
  if (auto reason = rejection(I, model_, object_, opt_, T, q, sweep)) return finish(reason), std::nullopt;
  grasps::GraspRecord rec;
  rec.hand = fh_.hand;
  rec.object = object_.name;
  rec.T_w = T.iso();
  rec.q = q;
  rec.method = "synth";
  rec.seed = int64_t(seed);  // attempt seeds are 63-bit: non-negative
  rec.score = e;
  st.accepted = 1;
  finish(nullptr);
  return rec;
}

grasps::GraspRecord GraspSynthesizer::reclose(const grasps::GraspRecord& r, const std::vector<double>& standoffs) const {
  if (r.q.size() != model_.dof())
    fail_input("GraspSynthesizer::reclose", "q has " + std::to_string(r.q.size()) + " values, hand '" + model_.name + "' has " + std::to_string(model_.dof()));
  const Impl& I = *impl_;
  EnergyWorkspace& ws = thread_workspace();
  thread_local std::vector<double> link_min;
  link_min.assign(model_.links.size(), INFINITY);
  const Sweep sweep{model_, object_, I.energy->samples(), ws.fk, link_min};
  const Pose T0 = Pose::from(r.T_w);
  const Eigen::Vector3d dir = T0.R * I.approach;
  Eigen::VectorXd open = model_.clamp(r.q);
  for (int d : I.closing) open[d] = I.open_q[d];
  grasps::GraspRecord best = r;
  best.score = INFINITY;
  for (double standoff : standoffs) {
    Pose T = T0;
    T.t -= dir * standoff;
    Eigen::VectorXd q = open;
    back_off_until_free(T, q, dir, sweep, opt_.max_backoff);  // still inside after it: closed from there anyway
    close_until_touch(I, model_, opt_, T, q, sweep);
    const double e = I.energy->evaluate(T, q, ws, false);
    if (e < best.score) best.T_w = T.iso(), best.q = q, best.score = e;
  }
  return best;
}

std::vector<grasps::GraspRecord> GraspSynthesizer::generate(int n, uint64_t seed, SynthStats* stats) const {
  if (n < 0) fail_input("GraspSynthesizer::generate", "n must be >= 0, got " + std::to_string(n));
  std::vector<grasps::GraspRecord> out;
  const long max_attempts = long(n) * opt_.max_attempts_per_grasp;
  long next = 0;
  // Fixed-size batches whose results are taken in index order: the output depends only on (seed, n).
  while (int(out.size()) < n && next < max_attempts) {
    long batch = std::min<long>(std::max<long>(2 * (n - long(out.size())), 16), max_attempts - next);
    std::vector<std::optional<grasps::GraspRecord>> res(static_cast<size_t>(batch));
    std::vector<SynthStats> st(static_cast<size_t>(batch));
    parallel_for(size_t(batch), opt_.jobs, [&](size_t i) { res[i] = candidate(attempt_seed(seed, uint64_t(next) + i), &st[i]); });
    for (long i = 0; i < batch && int(out.size()) < n; ++i) {
      if (stats) stats->add(st[size_t(i)]);
      if (res[size_t(i)]) out.push_back(std::move(*res[size_t(i)]));
    }
    next += batch;
  }
  return out;
}

}  // namespace funco::synth
