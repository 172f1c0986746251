#pragma once
// The D(R,O) grasp evaluation protocol in Simbody (docs/design.md §9; choices measured in docs/simulation.md):
// hand links as bodies, the root welded to Ground at T_w (Ground frame = object frame), every joint
// position-controlled (MobilityLinearSpring + MobilityLinearDamper, limits by MobilityLinearStop), the object
// a free body at the origin, contact by a Force::Custom: hand surface samples against the object SDF with
// Hunt-Crossley normal force and regularised Coulomb friction, integrated by CPodes (implicit BDF).
// Closing rule from the hand's functional annotation: roles[d].closing_sign, abduction joints held.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "eval/contact_shape.hpp"
#include "models/hand/functional.hpp"
#include "models/hand/hand_model.hpp"
#include "models/geometry/pose.hpp"
#include "models/hand/surface_depth.hpp"

namespace funco::eval {

// Bumped whenever a change can alter simulation outcomes; cached results (eval and grasps stages) key on it.
// 4: success needs the validity rule (surface depth at the grasp pose <= max_penetration), depths on the real surfaces,
//    Hunt-Crossley dissipation 50 s/m instead of 1.
constexpr int kSimulatorVersion = 4;

struct SimOptions {
  // Protocol (docs/design.md §9).
  double object_density = 500;       // kg/m^3
  double joint_stiffness = 1000;     // N m / rad (N / m for prismatic joints)
  double joint_damping = 200;        // N m s / rad
  double open_fraction = 0.25;       // outer = q + open_fraction * (open limit - q)
  double squeeze_fraction = 0.15;    // inner = q + squeeze_fraction * (closing limit - q)
  double close_seconds = 1.0;
  double disturb_seconds = 1.0;      // per direction: +x, +y, +z, -x, -y, -z
  double disturb_accel = 0.5;        // force = disturb_accel * object mass (N)
  double success_displacement = 0.02;  // m, object displacement over the disturbance phases
  // Validity rule: a grasp whose hand overlaps the object deeper than max_penetration at the grasp pose (measured
  // on the real surfaces, models/hand/surface_depth.hpp) fails with "penetration" however well it holds; validate
  // mode still simulates it (SimResult::held is the paper's protocol alone). Filter mode is the training-set
  // filter (docs/design.md §8): it rejects such a grasp without simulating it and also needs |final object position| <=
  // filter_position.
  double max_penetration = kMaxValidPenetration;  // m
  double depth_resolution = kDepthResolution;     // m, covering radius of the depth measure
  bool filter_mode = false;
  double filter_position = 0.05;
  // Contact model.
  double friction = 3.0;
  double contact_stiffness = 2e5;    // N/m per sample point (>= 1e5, docs/design.md §9)
  double contact_dissipation = 50;   // Hunt-Crossley c (s/m): f_n = k d (1 + c d_dot); 50 makes a finger's impact at
                                     // ~0.05 m/s nearly inelastic, as in a rigid-contact engine (docs/simulation.md)
  double slip_velocity = 5e-3;       // m/s, friction regularisation: f_t = mu f_n v / sqrt(v^2 + vs^2)
  double sample_spacing = 0.008;     // m, hand surface samples: ceil(area / spacing^2) per link, clamped
  int min_samples_per_link = 40, max_samples_per_link = 150;
  uint64_t sample_seed = 11;
  double link_density = 1000;        // kg/m^3 of each link's collision bounding box (x 0.5 fill)
  double min_link_mass = 0.005;      // kg
  double joint_stop_stiffness = 1e4;  // MobilityLinearStop, N m / rad
  double joint_stop_dissipation = 1.0;
  // Integration.
  double accuracy = 1e-3;
  double report_interval = 0.05;     // s: NaN / explosion / CPU budget checks happen at every report
  double explode_distance = 10.0;    // m: object farther than this from the origin = exploded (a free
                                     // object under the six disturbances ends 2.6 m away)
  double cpu_budget = 20.0;          // CPU seconds per grasp before it is stopped ("timeout")
  // Once the object provably cannot touch the hand again (its COM path under the remaining pushes stays
  // farther from the wrist than the hand's reach + the object's size), its remaining free flight is computed in
  // closed form (COM) and by RK4 (torque-free rotation) instead of by CPodes. Same protocol, fewer steps.
  bool ballistic_exit = true;
  // Joints that hold their value while the hand closes (abduction joints, joints moving no part; docs/design.md §9) are
  // welded at it instead of held by the stiff PD: each one removes two states from every finite-difference
  // Jacobian column CPodes computes (about 20 % of the CPU; docs/simulation.md).
  bool weld_held_joints = true;
  // Reuse a body's contact force while its pose and velocity and the object's are bit-identical to the
  // previous force evaluation (most of CPodes' Jacobian columns). Exact: results do not change.
  bool reuse_body_forces = true;
};

struct SimResult {
  bool success = false;                // held and valid (penetration <= SimOptions::max_penetration)
  std::string failure;                 // empty on success: "penetration" (the validity rule; takes precedence) or
                                       // protocol_failure
  bool held = false;                   // the paper's protocol alone: "success, protocol only, not physically valid"
  std::string protocol_failure;        // empty when held: "nan input", "bad input: ...", "nan", "exploded",
                                       // "timeout", "integrator failure: ...", "displaced", "off origin",
                                       // "not simulated" (filter mode skips grasps that fail the validity rule)
  double penetration = 0;              // m: depth at the grasp pose on the real surfaces (SurfaceDepth)
  std::string penetration_link;        // the link of the deepest point (empty when nothing overlaps)
  bool penetration_object_side = false;  // true: an object surface point inside that link was deepest
  double displacement = NAN;           // |p_end - p_after_closing| (m)
  double closing_displacement = NAN;   // |p_after_closing| (m)
  Eigen::Vector3d final_position = Eigen::Vector3d::Constant(NAN);  // object origin, object (= Ground) frame
  Eigen::Matrix3d final_rotation = Eigen::Matrix3d::Constant(NAN);
  double start_penetration = 0;        // m: the same depth at the outer (start) state of the closing rule
  int contacts_after_closing = 0;      // penetrating sample points
  int links_in_contact = 0;            // links with at least one penetrating sample after closing
  int contacts_final = 0;
  double simulated_seconds = 0;
  double cpu_seconds = 0;
  long steps = 0;                      // internal integrator steps
  double ballistic_from = NAN;         // s: simulated time from which the free flight was computed in closed form
};

// Outer (start) and inner (set-point) joint vectors of the closing rule, clamped to the limits.
void closing_targets(const HandModel& m, const FunctionalHand& fh, const Eigen::VectorXd& q, double open_fraction,
                     double squeeze_fraction, Eigen::VectorXd& outer, Eigen::VectorXd& inner);

struct GraspInput {
  Pose T_w;
  Eigen::VectorXd q;
};

// An engine that runs the whole protocol for one grasp: GraspSimulator (Simbody, the evaluator) or MujocoSimulator
// (eval/mujoco_sim.hpp, the cross-check). The base holds what both share and does what both do around their
// dynamics: input checks, the closing rule's targets, the validity measure, filter mode's early exit and the
// verdict (held from the protocol, success = held and valid).
class GraspEngine {
 public:
  // The model, functional hand and shape must outlive the engine. InputError, naming `engine`, without a shape,
  // when the functional hand does not match the model, or when the object has no positive mass.
  GraspEngine(const std::string& engine, const HandModel& model, const FunctionalHand& functional,
              std::shared_ptr<const ContactShape> shape, SimOptions options);
  virtual ~GraspEngine() = default;
  GraspEngine(const GraspEngine&) = delete;
  GraspEngine& operator=(const GraspEngine&) = delete;

  // Runs the whole protocol for one grasp; never throws for a bad grasp (the failure names why). Thread-safe.
  SimResult simulate(const Pose& T_w, const Eigen::VectorXd& q) const;
  // Depth of the hand in the object on the real surfaces (the validity rule's measure).
  Penetration depth(const Pose& T_w, const Eigen::VectorXd& q, const std::vector<int>& links = {}) const {
    return depth_.measure(T_w, q, links);
  }
  const HandModel& model() const { return model_; }
  const FunctionalHand& functional() const { return fh_; }
  const ContactShape& shape() const { return *shape_; }
  const SimOptions& options() const { return opt_; }
  const ShapeMass& object_mass() const { return mass_; }

 protected:
  // The dynamics from the start state `outer` toward the set-point `inner`: fills res (displacement, positions,
  // contacts, time, steps) and returns the protocol's failure, empty when the object held. May throw (then
  // "integrator failure: ...").
  virtual std::string run_protocol(const Pose& T_w, const Eigen::VectorXd& outer, const Eigen::VectorXd& inner,
                                   double cpu0, SimResult& res) const = 0;

  const HandModel& model_;
  const FunctionalHand& fh_;
  std::shared_ptr<const ContactShape> shape_;
  SimOptions opt_;
  ShapeMass mass_;
  SurfaceDepth depth_;
};

// Per-thread CPU seconds (the engines' budget clock).
double thread_cpu_seconds();

// The engines `funco eval --engine/--engines` knows, the evaluator first.
inline const std::vector<std::string>& engine_names() {
  static const std::vector<std::string> names = {"simbody", "mujoco"};
  return names;
}
// InputError naming `name` unless it is one of engine_names().
void check_engine(const std::string& name);

class GraspSimulator : public GraspEngine {
 public:
  // See GraspEngine. Concurrent simulate calls build their own Simbody systems.
  GraspSimulator(const HandModel& model, const FunctionalHand& functional, std::shared_ptr<const ContactShape> shape,
                 SimOptions options = {});
  ~GraspSimulator() override;

  // Deepest penetration (>= 0) of the contact model's hand samples into the object for this FK state.
  // deepest_link (optional): the link holding that sample, −1 when no sample is inside.
  double penetration(const Pose& T_w, const Eigen::VectorXd& q, int* deepest_link = nullptr) const;
  int sample_count() const;

  struct Impl;

 private:
  std::string run_protocol(const Pose& T_w, const Eigen::VectorXd& outer, const Eigen::VectorXd& inner, double cpu0,
                           SimResult& res) const override;
  std::unique_ptr<Impl> impl_;
};

// Simulates every grasp, `jobs` in parallel (0 = all cores), deterministic per grasp, with a Progress bar
// labelled `label` (none when empty). Pins the BLAS used by Simbody to one thread first.
std::vector<SimResult> evaluate_grasps(const GraspEngine& engine, const std::vector<GraspInput>& grasps, int jobs = 0,
                                       const std::string& label = "simulate");

// Best effort: one BLAS thread for Simbody's LAPACK calls (OpenBLAS if that is what is loaded).
void pin_blas_threads();

}  // namespace funco::eval
