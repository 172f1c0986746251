#pragma once
// `generate` stage: a trained FunCo checkpoint + any annotated hand + an object (from the object cache or a
// point-cloud file) → N grasps (GraspRecord, method "funco") written atomically, with a timing breakdown.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/grasps/record.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "models/funco/checkpoint.hpp"
#include "models/funco/generator.hpp"
#include "models/object/object_model.hpp"
#include "models/nn/tensor.hpp"

namespace funco::synth {
class GraspSynthesizer;
}  // namespace funco::synth

namespace funco {

struct GenerateOptions {
  std::string hand;
  std::string object;          // "dataset+name" from the object cache (or empty with cloud)
  std::filesystem::path cloud; // point cloud file: .xyz/.txt/.csv (x y z per line, object frame, m)
  std::string name;            // object id written to the records (default: object, or the cloud file stem)
  int64_t n = 10;
  std::filesystem::path ckpt;
  std::filesystem::path out;   // grasp file (.csv, .jsonl, .fgs); empty = do not write
  uint64_t seed = 1;
  int jobs = 0;
  model::SamplingOverrides sampling;  // DDIM steps / η / noise scale; negative: the checkpoint config's
  // The hands are built with the representation the checkpoint was trained with (--no-fpa/--no-cfa ablations).
  // Set (by generate --no-fpa/--no-cfa): the representation the user expects; another one is refused (InputError).
  std::optional<model::Representation> representation;
  // After the IK, neither part of the paper's method (their time counts as IK; the records' method gets the suffix):
  // clear = the synthesiser's LM on the penetration, self and limit terms only, i.e. the hand moved just out of
  // the object with no pull toward contacts ("+clear"); full = first its whole energy (contact, force closure as
  // well), then the clearing ("+refine"). Each LM is repeated with the overlaps the real-surface measure still finds
  // (kSurfaceRounds; GraspSynthesizer::refine), so the grasps are clear on the evaluator's measure.
  enum class Refinement { none, clear, full } refinement = Refinement::none;
  // Best of K (needs a refinement; not the paper's method): n·K grasps are generated and refined, and grasp i keeps
  // the one of candidates i, i + n, …, i + (K−1)n with the lowest synthesiser energy (contact, force closure,
  // penetration, self, limits: GraspEnergy with the default weights), which is its `score`; method += "+bestK".
  // The simulator is not consulted. Timings count all K candidates.
  int best_of = 1;
  // Reclose (needs a refinement; not the paper's method): every generated candidate gets a second one, the
  // synthesiser's closing from its wrist pose (GraspSynthesizer::reclose over kRecloseStandoffs), refined the same
  // way; the lower-energy one of each pair competes for the slot as --best-of does; method += "+reclose".
  bool reclose = false;
};

// Where --reclose backs the opened hand off before closing it (m along the approach axis; negative: forward):
// a gripper whose closed fingers still leave a gap (Robotiq-3F) holds an object at its fingertips, not at the palm.
inline const std::vector<double> kRecloseStandoffs{-0.01, 0, 0.01, 0.02, 0.03, 0.04, 0.05};

// Real-surface rounds of each refinement LM: on 180 generated grasps, 4 rounds took --clear's median depth at the
// grasp pose from 6.5 mm (the coarse samples alone) to 0.8 mm, --refine's to 0.5 mm (docs/model.md).
constexpr int kSurfaceRounds = 4;

// Ours: the steps after the IK this toolkit adds to the paper's method, each fixed on the selection set before its
// held-out run (docs/log.md, sessions 23 and 25): --refine --best-of kOursBestOf --reclose. The demo, `funco bench
// generate`, `make model-eval`'s funco_best row and `make paper` use it (the Makefile's funco_best_FLAGS spells it).
constexpr int kOursBestOf = 3;
GenerateOptions ours(GenerateOptions o);  // o with those steps set

// "" / "+clear" / "+refine": what a refinement appends to the records' method.
std::string refinement_suffix(GenerateOptions::Refinement r);
// What the options append to the records' method: the refinement's suffix, then "+bestK" for best_of = K > 1.
std::string method_suffix(const GenerateOptions& opt);

// The energy of each record under `scorer`'s GraspEnergy (best-of ranks by a synthesiser with the default
// SynthOptions); `jobs` threads.
std::vector<double> grasp_energies(const synth::GraspSynthesizer& scorer, const std::vector<grasps::GraspRecord>& records,
                                   int jobs);

// Applies the refinement to each record (its method gets the suffix); `jobs` threads. `full`: the default-weight
// synthesiser of --refine's first LM when the caller has built one (it takes ~0.03-0.4 s per hand x object), else
// it is built here.
void refine_grasps(const LoadedHand& hand, const object::ObjectModel& object, GenerateOptions::Refinement r,
                   std::vector<grasps::GraspRecord>& records, int jobs, const synth::GraspSynthesizer* full = nullptr);

struct GenerateResult {
  std::vector<grasps::GraspRecord> grasps;
  std::vector<double> ik_rms;
  model::GenerateTiming timing;
  int64_t cloud_points = 0;
  double object_scale = 0;
  model::Representation representation;  // the checkpoint's, which the hand tensors were built with
  nlohmann::json to_json() const;
};

// Reads an N×3 point cloud (whitespace or comma separated; '#' comments). InputError naming the file and line.
nn::Tensor read_point_cloud(const std::filesystem::path& path);

// The committed `cpu` checkpoint (models/checkpoints/funco_cpu.ckpt, reproduced by `make train` then `make train-union`).
std::filesystem::path default_model_checkpoint();

// The checkpoint loaded once; hands (model, tensors, generator) and objects loaded on first use and kept, so a
// sweep over hands × objects (or the demo) loads each once, not once per pair. Each hand's parts and tensors are
// built with the checkpoint's representation; --refine/--clear/--best-of use its annotated parts either way (the
// synthesiser needs their labels, and the step after the IK is not part of the representation). Not thread-safe.
class GenerateSession {
 public:
  GenerateSession(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                  const std::filesystem::path& ckpt, int jobs);
  ~GenerateSession();
  // Everything of `opt` but ckpt and jobs (the session's).
  GenerateResult run(const GenerateOptions& opt);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A sweep: opt.n grasps for every hand x object pair (hands outer, objects inner), in pair order; pair (h, o) is
// sampled with seed hash64("h|o|opt.seed") alone, so a pair's grasps do not depend on the rest of the sweep.
// method: when not empty, the records' method label instead of "funco" (the options' suffixes still appended).
// opt.hand, opt.object, opt.cloud and opt.out are not used.
// Under mpirun (docs/scaling.md) every rank calls it: the pairs are split over the ranks (dist::shard), each
// generates its own with `opt.jobs` threads, and rank 0 gets every record, in pair order, the same bytes as one
// process; the other ranks get none. The timing is summed over the ranks on every rank.
struct GenerateSweepResult {
  std::vector<grasps::GraspRecord> grasps;
  model::GenerateTiming timing;
};
GenerateSweepResult run_generate_sweep(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                       GenerateOptions opt, const std::vector<std::string>& hands,
                                       const std::vector<std::string>& objects, const std::string& method);

// One run in its own session.
GenerateResult run_generate_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                  const GenerateOptions& opt);

}  // namespace funco
