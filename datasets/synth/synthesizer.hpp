#pragma once
// Grasp synthesiser for any annotated hand on any object (docs/design.md §8, docs/synthesis.md): sample an approach
// (surface point, normal, roll, palm distance), open the hand, close every closing joint until its subtree
// touches the object SDF, refine (wrist + joints) by Levenberg-Marquardt on a differentiable energy
// (contact distance, force closure, object penetration, fingertip and link-capsule self-penetration, joint
// limits), then reject what penetrates, collides with itself, touches with fewer than two fingers or fails the simulator's
// start-penetration rule. Everything comes from the functional annotation: no per-hand tables.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/grasps/record.hpp"
#include "datasets/synth/energy.hpp"
#include "models/hand/functional.hpp"
#include "models/hand/hand_model.hpp"
#include "models/object/object_model.hpp"

namespace funco::synth {

// Bumped whenever a change alters what generate() returns for given options and seed (cached grasp sets key on it).
constexpr int kSynthVersion = 2;

struct SynthOptions {
  // Approach sampling.
  double palm_distance_min = 0.0;     // m: palm region centroid above the surface point, along the normal
  double palm_distance_max = 0.02;
  double approach_tilt = 0.35;        // rad: max tilt of the approach axis away from -normal
  double abduction_spread = 0.6;      // abduction joints sampled in this central fraction of their range
  double open_jitter = 0.15;          // closing joints start within this fraction of range of the open limit
  double max_backoff = 0.15;          // m: the open hand is moved back along the normal until free, at most this
                                      // (wide-open grippers such as ezgripper need ~10 cm)
  // Closing.
  int close_steps = 80;               // steps from the open limit to the closing limit
  double touch_distance = 0.0015;     // m: a joint stops when its subtree comes this close
  // Energy (see energy.hpp for the formulas).
  EnergyWeights weights;
  // Optimiser.
  int refine_iterations = 40;
  double lm_lambda = 1e-2;            // initial Levenberg-Marquardt damping (relative to diag(JᵀJ))
  double max_step_translation = 0.005, max_step_rotation = 0.05, max_step_joint = 0.1;  // per iteration
  // Rejection.
  double max_penetration = 0.002;     // m: deepest hand sample inside the object after refinement
  double start_penetration = 0.004;   // m: at the simulator's outer state (opened by sim_open_fraction)
  double sim_open_fraction = 0.25;    // the simulator's outer state (SimOptions::open_fraction)
  double contact_distance = 0.003;    // m: a finger touches when one of its samples is this close
  int min_fingers = 2;                // distinct digits touching (the thumb counts as one)
  double min_opposition = 0.5;        // two touching digits/palm with object normals n_a·n_b <= -this (-1: off)
  double max_palm_distance = 0.03;    // m: palm samples' closest approach to the surface
  bool self_collision = true;         // FCL between non-adjacent link collision meshes
  // Hand surface samples (same rule as the simulator's contact samples, so the penetration checks agree).
  double sample_spacing = 0.008;
  int min_samples_per_link = 40, max_samples_per_link = 150;
  uint64_t sample_seed = 11;
  double check_penetration = 0.004;   // m: final check on the real surfaces (SurfaceDepth, the validity rule's
                                      // measure; its rule is kMaxValidPenetration)
  // generate(): attempts per requested grasp before giving up, threads (0 = all cores).
  int max_attempts_per_grasp = 25;
  int jobs = 0;

  void validate() const;  // InputError naming the bad option
};

// Every option as JSON (cache keys and grasp-set manifests): keep it in step with SynthOptions.
nlohmann::json options_json(const SynthOptions& o);
// Sets one scalar option by its field name (weights by theirs: "link_self"); InputError for an unknown name.
void set_option(SynthOptions& o, const std::string& name, double value);

struct SynthStats {
  int attempts = 0, accepted = 0;
  int rejected_approach = 0;     // the open hand could not be placed free of the object
  int rejected_penetration = 0;  // object penetration after refinement
  int rejected_start = 0;        // penetration at the simulator's outer state
  int rejected_self = 0;         // self-collision
  int rejected_no_contact = 0;   // fewer than min_fingers touching
  int rejected_opposition = 0;   // no two contacts with opposing object normals
  int rejected_palm = 0;         // wrist too far from the object
  double cpu_seconds = 0;        // thread CPU time summed over attempts
  void add(const SynthStats& o);
};

class GraspSynthesizer {
 public:
  // model/functional/object must outlive it. InputError for bad options or a hand without fingers.
  GraspSynthesizer(const HandModel& model, const FunctionalHand& functional, const object::ObjectModel& object,
                   SynthOptions options = {});
  ~GraspSynthesizer();
  GraspSynthesizer(const GraspSynthesizer&) = delete;
  GraspSynthesizer& operator=(const GraspSynthesizer&) = delete;

  // Up to n accepted candidates, deterministic for (seed, n) and independent of the thread count.
  // record.method = "synth", record.seed = per-candidate seed, record.score = final energy.
  std::vector<grasps::GraspRecord> generate(int n, uint64_t seed, SynthStats* stats = nullptr) const;
  // One candidate from one seed (std::nullopt when rejected; stats says why).
  std::optional<grasps::GraspRecord> candidate(uint64_t seed, SynthStats* stats = nullptr) const;

  // The refinement step alone (LM on the energy, no rejection) from a given grasp, e.g. a generated one:
  // same hand, q clamped to the limits; score = final energy. Then up to surface_rounds times: where the real
  // surfaces still overlap by more than surface_tolerance (SurfaceDepth, the validity rule's measure, which finds
  // what the coarse samples miss: edges between them, object corners inside a link), those points join the
  // penetration term and LM runs again, so the result is clear on the measure the evaluator uses.
  grasps::GraspRecord refine(const grasps::GraspRecord& grasp, int surface_rounds = 0,
                             double surface_tolerance = 0.0005) const;
  // Another start for a given grasp (e.g. a generated one), the way candidate() closes a hand: its wrist orientation
  // kept, the hand opened (closing joints at their open limits, the others as given), moved back along the approach
  // axis by each of `standoffs` (m; negative: forward), backed off until free and closed until touch. Of those
  // closings, the one of lowest energy; no LM and no rejection (refine() after it). score = its energy.
  grasps::GraspRecord reclose(const grasps::GraspRecord& grasp, const std::vector<double>& standoffs) const;
  const GraspEnergy& energy() const;
  const SynthOptions& options() const { return opt_; }
  // Seed of attempt i of generate(seed): splitmix64 of both, 63 bits (fits record.seed).
  static uint64_t attempt_seed(uint64_t seed, uint64_t i);

  struct Impl;

 private:
  EnergyWorkspace& thread_workspace() const;
  double lm_refine(Pose& T, Eigen::VectorXd& q, EnergyWorkspace& ws, const std::vector<Overlap>* overlaps = nullptr) const;
  const HandModel& model_;
  const FunctionalHand& fh_;
  const object::ObjectModel& object_;
  SynthOptions opt_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace funco::synth
