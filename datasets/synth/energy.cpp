#include "datasets/synth/energy.hpp"

#include <cmath>

#include <Eigen/Geometry>

#include "pipeline/core/error.hpp"

namespace funco::synth {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// The region point of a part nearest its region centroid (the part frame origin), in frame_link coordinates.
bool region_point(const FunctionalPart& part, ContactPoint& out) {
  int best = -1;
  double best_d = INFINITY;
  for (size_t k = 0; k < part.cloud.size(); ++k) {
    if (k >= part.region_weight.size() || part.region_weight[k] <= 0) continue;
    double d = part.cloud[k].norm();
    if (d < best_d) best_d = d, best = int(k);
  }
  if (best < 0) return false;
  out.link = part.frame_link;
  out.digit = int(part.digit);
  out.p = part.local * part.cloud[size_t(best)];
  out.c = part.local.R.col(1).normalized();
  return true;
}

}  // namespace

std::vector<ContactPoint> energy_contacts(const HandModel& m, const FunctionalHand& fh) {
  (void)m;
  std::vector<ContactPoint> out;
  // Per digit, the most distal part (by part type) with an interaction region.
  for (int digit = 1; digit < kDigits; ++digit) {
    const FunctionalPart* best = nullptr;
    for (const auto& part : fh.parts)
      if (int(part.digit) == digit && (!best || int(part.type) > int(best->type))) {
        ContactPoint tmp;
        if (region_point(part, tmp)) best = &part;
      }
    ContactPoint c;
    if (best && region_point(*best, c)) out.push_back(c);
  }
  ContactPoint palm;
  if (!fh.parts.empty() && region_point(fh.parts[0], palm)) {
    palm.digit = 0;
    out.push_back(palm);
  }
  return out;
}

void apply_step(const Eigen::Ref<const Eigen::VectorXd>& delta, Pose& T_w, Eigen::VectorXd& q) {
  Eigen::Vector3d w = delta.segment<3>(3);
  double a = w.norm();
  Eigen::Matrix3d dR = a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
  T_w.R = dR * T_w.R;
  T_w.t = dR * T_w.t + delta.head<3>();
  q += delta.tail(q.size());
}

EnergyWorkspace::EnergyWorkspace(const HandModel& m, int max_rows, int contacts)
    : fk(m), r(max_rows), J(max_rows, 6 + m.dof()), Jp(3, 6 + m.dof()), Jq(3, 6 + m.dof()), xc(size_t(contacts)),
      cc(size_t(contacts)), Jx(size_t(contacts), Eigen::MatrixXd(3, 6 + m.dof())), Jc(size_t(contacts), Eigen::MatrixXd(3, 6 + m.dof())) {}

GraspEnergy::GraspEnergy(const HandModel& m, const FunctionalHand& fh, const object::SdfGrid& sdf, Eigen::Vector3d com,
                         double scale, std::vector<SurfaceSample> samples, EnergyWeights w)
    : m_(m), sdf_(sdf), com_(com), scale_(scale), samples_(std::move(samples)), w_(w), contacts_(energy_contacts(m, fh)) {
  if (sdf_.empty()) throw InputError("GraspEnergy: the object has no SDF grid");
  if (!(scale_ > 0)) throw InputError("GraspEnergy: object scale must be positive");
  int n = int(contacts_.size());
  max_rows_ = n + 6 + n * n + int(samples_.size()) + m.dof();
}

void GraspEnergy::set_link_pairs(std::vector<Capsule> capsules, std::vector<std::pair<int, int>> pairs) {
  for (auto [i, j] : pairs)
    if (i < 0 || j < 0 || size_t(i) >= capsules.size() || size_t(j) >= capsules.size())
      throw InputError("GraspEnergy::set_link_pairs: capsule index out of range");
  max_rows_ += int(pairs.size()) - int(pairs_.size());
  capsules_ = std::move(capsules);
  pairs_ = std::move(pairs);
}

EnergyWorkspace GraspEnergy::workspace() const { return EnergyWorkspace(m_, max_rows_, int(contacts_.size())); }

double GraspEnergy::evaluate(const Pose& T_w, const Eigen::VectorXd& q, EnergyWorkspace& ws, bool jac,
                             const std::vector<Overlap>* overlaps) const {
  if (const int need = max_rows_ + (overlaps ? int(overlaps->size()) : 0); ws.r.size() < need)
    ws.r.resize(need), ws.J.resize(need, ws.J.cols());
  forward_kinematics(m_, T_w, q, ws.fk);
  const double L = w_.length_unit;
  EnergyTerms t;
  int rows = 0;
  auto push = [&](double r, double& term) {
    ws.r[rows] = r;
    term += 0.5 * r * r;
    return rows++;
  };
  const size_t nc = contacts_.size();
  Eigen::Vector3d g;
  for (size_t i = 0; i < nc; ++i) {
    const ContactPoint& c = contacts_[i];
    const Pose& P = ws.fk.link[size_t(c.link)];
    ws.xc[i] = P * c.p;
    ws.cc[i] = P.R * c.c;
    double s = sdf_.sdf_and_grad(ws.xc[i], g);
    double a = std::sqrt(w_.contact * (c.digit == 0 ? w_.palm_weight : 1.0)) / L;
    int row = push(a * s, t.contact);
    if (jac) {
      point_jacobian(m_, ws.fk, c.link, ws.xc[i], ws.Jx[i]);
      point_jacobian(m_, ws.fk, c.link, ws.xc[i] + ws.cc[i], ws.Jc[i]);
      ws.Jc[i] -= ws.Jx[i];
      ws.J.row(row).noalias() = (a * g.transpose()) * ws.Jx[i];
    }
  }
  // Net wrench of unit closing forces.
  {
    const double a = std::sqrt(w_.force_closure);
    Eigen::Vector3d F = Eigen::Vector3d::Zero(), T = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < nc; ++i) {
      F += ws.cc[i];
      T += (ws.xc[i] - com_).cross(ws.cc[i]) / scale_;
    }
    int r0 = rows;
    for (int k = 0; k < 3; ++k) push(a * F[k], t.force_closure);
    for (int k = 0; k < 3; ++k) push(a * T[k], t.force_closure);
    if (jac) {
      ws.J.middleRows(r0, 6).setZero();
      for (size_t i = 0; i < nc; ++i) {
        ws.J.middleRows(r0, 3) += a * ws.Jc[i];
        ws.J.middleRows(r0 + 3, 3).noalias() += (a / scale_) * (skew(ws.xc[i] - com_) * ws.Jc[i] - skew(ws.cc[i]) * ws.Jx[i]);
      }
    }
  }
  // Finger contact points closer than self_distance.
  for (size_t i = 0; i < nc; ++i)
    for (size_t j = i + 1; j < nc; ++j) {
      if (contacts_[i].digit == 0 || contacts_[j].digit == 0) continue;
      Eigen::Vector3d d = ws.xc[i] - ws.xc[j];
      double n = d.norm();
      if (n >= w_.self_distance || n < 1e-12) continue;
      double a = std::sqrt(w_.self) / L;
      int row = push(a * (w_.self_distance - n), t.self);
      if (jac) ws.J.row(row).noalias() = (-a / n * d.transpose()) * (ws.Jx[i] - ws.Jx[j]);
    }
  // Capsule proxies of links on different branches closer than their radii.
  if (w_.link_self > 0) {
    const double a = std::sqrt(w_.link_self) / L;
    for (auto [i, j] : pairs_) {
      const Capsule &A = capsules_[size_t(i)], &B = capsules_[size_t(j)];
      const Pose &Pa = ws.fk.link[size_t(A.link)], &Pb = ws.fk.link[size_t(B.link)];
      const Eigen::Vector3d a0 = Pa * A.a, a1 = Pa * A.b, b0 = Pb * B.a, b1 = Pb * B.b;
      double s, u;
      double dist = segment_closest(a0, a1, b0, b1, s, u);
      if (dist >= A.radius + B.radius || dist < 1e-12) continue;
      int row = push(a * (A.radius + B.radius - dist), t.link_self);
      if (jac) {
        const Eigen::Vector3d pa = a0 + s * (a1 - a0), pb = b0 + u * (b1 - b0);
        point_jacobian(m_, ws.fk, A.link, pa, ws.Jp);
        point_jacobian(m_, ws.fk, B.link, pb, ws.Jq);
        ws.J.row(row).noalias() = (-a / dist * (pa - pb).transpose()) * (ws.Jp - ws.Jq);
      }
    }
  }
  // Hand points inside the object: the samples, and the hand points among the overlaps.
  const double ap = std::sqrt(w_.penetration) / L;
  auto hand_point = [&](int link, const Eigen::Vector3d& y) {
    double v = sdf_.sdf(y);
    if (v >= 0) return;
    if (!jac) {
      push(-ap * v, t.penetration);
      return;
    }
    v = sdf_.sdf_and_grad(y, g);
    int row = push(-ap * v, t.penetration);
    point_jacobian(m_, ws.fk, link, y, ws.Jp);
    ws.J.row(row).noalias() = (-ap * g.transpose()) * ws.Jp;
  };
  for (const auto& s : samples_) hand_point(s.link, ws.fk.link[size_t(s.link)] * s.p);
  // Object points the real-surface measure found inside a link, against that link's surface.
  if (overlaps)
    for (const Overlap& o : *overlaps) {
      const Pose& P = ws.fk.link[size_t(o.link)];
      const Eigen::Vector3d y = P * o.link_point;
      if (!o.object_side) {
        hand_point(o.link, y);
        continue;
      }
      const Eigen::Vector3d n = P.R * o.link_normal, d = y - o.object_point;
      const double v = n.dot(d);
      if (v <= 0) continue;
      int row = push(ap * v, t.penetration);
      if (jac) {  // dv = dn·d + n·dy, with dn = J(y + n) − J(y)
        point_jacobian(m_, ws.fk, o.link, y, ws.Jp);
        point_jacobian(m_, ws.fk, o.link, y + n, ws.Jq);
        ws.Jq -= ws.Jp;
        ws.J.row(row).noalias() = ap * (d.transpose() * ws.Jq + n.transpose() * ws.Jp);
      }
    }
  // Joint-limit hinge.
  const double al = std::sqrt(w_.limit);
  for (int d = 0; d < m_.dof(); ++d) {
    double v = std::max(q[d] - m_.upper[d], 0.0) + std::min(q[d] - m_.lower[d], 0.0);
    if (v == 0) continue;
    int row = push(al * v, t.limit);
    if (jac) {
      ws.J.row(row).setZero();
      ws.J(row, 6 + d) = al;
    }
  }
  ws.rows = rows;
  t.total = t.contact + t.force_closure + t.penetration + t.self + t.link_self + t.limit;
  ws.terms = t;
  return t.total;
}

}  // namespace funco::synth
