#pragma once
// `eval` stage: every grasp of a grasp file simulated with the D(R,O) protocol, grouped by hand x object, on
// all cores. The result document (one JSON object, schema in docs/formats.md) is cached per grasp file, mode and
// engines; it is rebuilt when the grasp file, a hand's annotation/URDF, an object's mesh or the protocol changes.
// perturb_wrist_m > 0 simulates every grasp with its wrist moved that far in a seeded random direction
// (eval::perturb_wrists), a robustness probe cached separately.
// Under mpirun (docs/scaling.md) every rank calls it: the grasps are split over the ranks, rank 0 gathers the results
// and alone reads and writes the cache; the other ranks get a null document.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace funco {

struct EvalStageOptions {
  bool filter_mode = false;
  int jobs = 0;
  bool force = false;             // simulate again even when the cached document is fresh
  double perturb_wrist_m = 0;
  // eval::engine_names(): the first gives the document's verdicts; each further one is simulated too and compared
  // ("engines", "agreement").
  std::vector<std::string> engines = {"simbody"};
  // Grasps between saves of the results so far (<item>.partial.bin in the cache), from which an interrupted run
  // resumes; 0: max(64, 8 x threads x ranks). The results do not depend on it.
  size_t save_every = 0;
};

struct EvalStageResult {
  nlohmann::json doc;  // {"grasps", "mode", "count", "perturb_wrist_m", "max_penetration_m", "engine", "success",
                       //  "success_protocol_only", "penetration_mm", "per_hand", "per_hand_object", "displacement_m",
                       //  ["engines", "agreement",] "results": [{hand, object, method, t, quat_wxyz, q, success, ...}]}
  bool rebuilt = false;
  size_t resumed = 0;  // results (grasps x engines) taken from an interrupted run's saved progress
};

EvalStageResult run_eval_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                               const std::filesystem::path& grasp_file, const EvalStageOptions& opt = {});

}  // namespace funco
