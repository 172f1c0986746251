#pragma once
// The synthesiser's differentiable grasp energy as a sum of squared residuals, E = ½ Σ r², over the grasp
// parameters (δt, δω, q): the wrist perturbation of point_jacobian (T_w <- (exp δω, δt) T_w) and the joints.
// Residuals (L = length_unit, sdf = object grid SDF, x_i contact points, c_i their closing directions):
//   contact      r_i = √(w_c ω_i) sdf(x_i) / L                 one per finger contact (+ the palm, ω = palm_weight)
//   force        r   = √w_fc [Σ c_i ; Σ (x_i − com) × c_i / s]  net wrench of unit closing forces (s = object scale)
//   penetration  r_j = √w_pen max(−sdf(y_j), 0) / L            every hand surface sample y_j
//   self         r_ij= √w_self max(d_self − |x_i − x_j|, 0) / L  finger contact pairs
//   links        r_ab= √w_link max(ρ_a + ρ_b − dist(seg_a, seg_b), 0) / L  capsule proxies of links on
//                different branches (capsules.hpp), so refinement pulls crossing fingers apart
//   limits       r_d = √w_lim (max(q_d − hi_d, 0) + min(q_d − lo_d, 0))
//   overlaps     (optional, per call) points the real-surface measure found overlapping (SurfaceDepth::overlaps):
//                a hand point y_k as a penetration sample; an object point p_k inside a link as the half-space
//                of the link's surface point y_k with outward normal n_k: r_k = √w_pen max(n_k·(y_k − p_k), 0) / L
// Contact points: per finger, the interaction-region point of its most distal part nearest the region
// centroid; per palm, the same on the wrist part. Closing directions: the parts' canonical closing axes.
// The Jacobian is analytic (point_jacobian; dc = J(x + c) − J(x)); the SDF gradient is the exact gradient of
// the trilinear interpolant, so ∇E = Jᵀr matches finite differences inside grid cells.
#include <vector>

#include <Eigen/Core>

#include "models/hand/functional.hpp"
#include "models/hand/hand_model.hpp"
#include "models/hand/surface_depth.hpp"
#include "datasets/synth/capsules.hpp"
#include "models/object/sdf.hpp"

namespace funco::synth {

struct EnergyWeights {
  double contact = 1.0;
  double palm_weight = 1.0;     // palm contact relative to a finger contact (measured: 0.3 lets the object slip)
  double force_closure = 0.3;
  double penetration = 30.0;
  double self = 10.0;
  double link_self = 10.0;      // link-vs-link capsule penetration (0: off)
  double limit = 100.0;
  double self_distance = 0.018;  // m between finger contact points
  double length_unit = 0.01;     // m
};

struct ContactPoint {
  int link = 0;
  int digit = 0;               // Digit of the part (0 = wrist / palm)
  Eigen::Vector3d p, c;        // point and unit closing direction in the link frame
};

struct EnergyTerms {
  double contact = 0, force_closure = 0, penetration = 0, self = 0, link_self = 0, limit = 0, total = 0;
};

// Per-thread scratch: sized once, evaluate() allocates only when given more overlaps than before.
struct EnergyWorkspace {
  FkWorkspace fk;
  Eigen::VectorXd r;
  Eigen::MatrixXd J;           // rows x (6 + D), only the first `rows` are valid
  Eigen::MatrixXd Jp, Jq;      // 3 x (6 + D) scratch
  std::vector<Eigen::Vector3d> xc, cc;   // world contact points / closing directions
  std::vector<Eigen::MatrixXd> Jx, Jc;   // their Jacobians
  int rows = 0;
  EnergyTerms terms;
  explicit EnergyWorkspace(const HandModel& m, int max_rows, int contacts);
};

class GraspEnergy {
 public:
  // samples: hand surface samples (link frame) for the penetration term. All references must outlive it.
  GraspEnergy(const HandModel& m, const FunctionalHand& fh, const object::SdfGrid& sdf, Eigen::Vector3d com, double scale,
              std::vector<SurfaceSample> samples, EnergyWeights w);

  // E at (T_w, q); with jacobian=true also ws.r / ws.J (first ws.rows rows), so ∇E = Jᵀr. overlaps (link-frame
  // points fixed to their links, object points fixed to the object) add their penetration rows; ws grows for them.
  double evaluate(const Pose& T_w, const Eigen::VectorXd& q, EnergyWorkspace& ws, bool jacobian,
                  const std::vector<Overlap>* overlaps = nullptr) const;
  EnergyWorkspace workspace() const;
  // Capsule proxies and the index pairs of them the link term tests (capsule_pairs); call before workspace().
  void set_link_pairs(std::vector<Capsule> capsules, std::vector<std::pair<int, int>> pairs);
  const std::vector<std::pair<int, int>>& link_pairs() const { return pairs_; }
  const std::vector<Capsule>& capsules() const { return capsules_; }

  const std::vector<ContactPoint>& contacts() const { return contacts_; }
  const std::vector<SurfaceSample>& samples() const { return samples_; }
  int dims() const { return 6 + m_.dof(); }
  const EnergyWeights& weights() const { return w_; }

 private:
  const HandModel& m_;
  const object::SdfGrid& sdf_;
  Eigen::Vector3d com_;
  double scale_;
  std::vector<SurfaceSample> samples_;
  EnergyWeights w_;
  std::vector<ContactPoint> contacts_;
  std::vector<Capsule> capsules_;
  std::vector<std::pair<int, int>> pairs_;
  int max_rows_ = 0;
};

// The contact points the energy uses (exposed for tests and the contact-count rule).
std::vector<ContactPoint> energy_contacts(const HandModel& m, const FunctionalHand& fh);

// Applies a parameter step: T_w <- (exp δω, δt) T_w, q += δq.
void apply_step(const Eigen::Ref<const Eigen::VectorXd>& delta, Pose& T_w, Eigen::VectorXd& q);

}  // namespace funco::synth
