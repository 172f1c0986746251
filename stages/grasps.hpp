#pragma once
// `grasps` stage (docs/design.md §8): training grasps for any annotated hand. Per hand x object it synthesises
// candidates in rounds (datasets/synth), simulates them in filter mode (stages/simulate) and keeps the
// survivors. Each round is committed to the cache as it finishes, so an interrupted run resumes where it
// stopped, and raising the target later only runs the missing rounds. `filter_grasps` filters any grasp
// records (e.g. CMap grasps from a D(R,O) cmap_dataset.pt) the same way.
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/grasps/grasp_set.hpp"
#include "datasets/synth/synthesizer.hpp"
#include "eval/simulator.hpp"

namespace funco {

struct GraspsStageOptions {
  std::vector<std::string> hands;    // default: the seen hands (hand_split())
  std::vector<std::string> objects;  // default: every present object of `split`
  std::string split = "train";
  int target = 30;                   // filtered grasps wanted per hand x object
  std::map<std::string, int> hand_target;  // per-hand override of target
  int round = 24;                    // candidates per round
  int max_candidates = 400;          // per hand x object: stop there even when short of the target
  uint64_t seed = 1;
  int jobs = 0;
  bool cached_only = false;          // assemble what the cache holds, run nothing
  // A grasp set written by this stage (e.g. the committed one): pairs missing from the cache whose key matches
  // the one recorded in its manifest start from its survivors and counters, so a fresh clone continues a run
  // instead of redoing it (the continuation is the same as an uninterrupted run). A set re-filtered by
  // filter_grasp_file carries its pairs over (PairProgress::carried_from). Empty: none.
  std::filesystem::path resume_from;
  synth::SynthOptions synth;
};

struct PairProgress {
  std::string hand, object;
  int rounds = 0, candidates = 0, attempts = 0, survivors = 0;
  double synth_cpu = 0, filter_cpu = 0;  // CPU seconds
  bool ran = false;                      // false: everything came from the cache (or the resume set)
  bool resumed = false;                  // started from the resume set
  nlohmann::json key;                    // what the pair's grasps depend on (recorded in the set's manifest)
  // The key of the earlier run a pair was carried over from (re-filtered under this simulator, see
  // filter_grasp_file): its first rounds were synthesised under that key's options. Null: not carried.
  nlohmann::json carried_from;
};

struct GraspsStageResult {
  std::vector<PairProgress> pairs;
  std::vector<grasps::GraspRecord> survivors;  // every pair's survivors, pair by pair
};

// Under mpirun (docs/scaling.md) every rank calls it: the pairs are split over the ranks (dist::shard of the
// object-major pair list), each rank builds and commits its own pairs to its cache, and rank 0 gets the whole
// result, the one-process one; the other ranks get an empty result.
GraspsStageResult run_grasps_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                   const GraspsStageOptions& opt);

// Writes the stage's survivors as a grasp set (.fgs) whose manifest records, per pair, the counters and the key
// (what `resume_from` reads back); other extensions get the records only.
// data_dir: the hands' URDFs, for a .pt output (D(R,O)'s layout).
void write_stage_grasp_set(const std::filesystem::path& out, const GraspsStageResult& res, const GraspsStageOptions& opt,
                           const std::filesystem::path& data_dir = {});
nlohmann::json pairs_json(const GraspsStageResult& res);

// Unfiltered candidates, n per hand x object (the synthesiser as a baseline method), deterministic per seed.
std::vector<grasps::GraspRecord> synthesize_candidates(const std::filesystem::path& cache_root,
                                                       const std::filesystem::path& data_dir,
                                                       const GraspsStageOptions& opt, int n);

// A robustness margin for the filter: a grasp is kept only when it also holds with its wrist moved `wrist_m` in
// `trials` random directions (trial t: eval::perturb_wrists(records, wrist_m, t), directions drawn per input index).
// Many single-pass survivors are marginal (docs/log.md, session 10: 91 % hold again, 68 % with the wrist 2 mm off).
struct RobustMargin {
  double wrist_m = 0;  // 0: the plain filter
  int trials = 2;
};

// Survivors of the filter-mode simulation, in input order; `results` (optional) gets every result of the records as
// they are (the margin's trials run only on their survivors). first_record: records[k] is record first_record + k
// of a larger list (an mpirun rank's share), in error messages and the margin's wrist directions alike.
std::vector<grasps::GraspRecord> filter_grasps(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                               const std::vector<grasps::GraspRecord>& records, const std::string& where,
                                               int jobs, std::vector<eval::SimResult>* results = nullptr,
                                               const RobustMargin& margin = {}, size_t first_record = 0);

// `funco grasps --filter`: the records of `file` (only `hands` / `objects` when given) through filter_grasps, one
// hand x object pair at a time in order of first appearance (each pair's survivors in file order), written to `out`
// (.fgs: with a manifest of the input's hash and the margin). After every pair the survivors so far and the finished
// pairs go to `<out stem>.partial.fgs`, and a run with the same input, selection and margin resumes from it: a filter
// of hours (`make grasps-robust`) can be stopped and continued, on another machine too. When `file` is a set this
// stage wrote, the .fgs output keeps its per-pair counters (`stage_pairs`, survivors recounted), so that after a
// simulator change `grasps --build --resume-from OUT` tops the re-filtered pairs up (`make grasps-refilter`).
// Returns the summary. Under mpirun (docs/scaling.md) every rank calls it: each pair's records are split over the
// ranks, rank 0 alone reads and writes the partial file and `out` and returns the summary; the others return null.
nlohmann::json filter_grasp_file(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                 const std::filesystem::path& file, const std::vector<std::string>& hands,
                                 const std::vector<std::string>& objects, const RobustMargin& margin,
                                 const std::filesystem::path& out, int jobs);

// Counts per hand, per split and per object, and diversity per hand (eval/metrics.hpp definition).
nlohmann::json grasp_set_stats(const std::filesystem::path& data_dir, const std::vector<grasps::GraspRecord>& records);

// The repository's committed training set (datasets/synthesised/train.fgs), reproduced by `make grasps`.
std::filesystem::path default_grasp_set();

}  // namespace funco
