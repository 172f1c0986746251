#pragma once
// `eval` stage: every grasp of a grasp file simulated with the D(R,O) protocol, grouped by hand x object, on
// all cores. The result document (one JSON object, schema in docs/formats.md) is cached per grasp file and mode;
// it is rebuilt when the grasp file, a hand's annotation/URDF, an object's mesh or the protocol changes.
// perturb_wrist_m > 0 simulates every grasp with its wrist moved that far in a seeded random direction
// (eval::perturb_wrists), a robustness probe cached separately.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace funco {

struct EvalStageResult {
  nlohmann::json doc;  // {"grasps", "mode", "count", "perturb_wrist_m", "mean_success_over_hands", "per_hand", "per_hand_object",
                       //  "displacement_m", "results": [{hand, object, method, t, quat_wxyz, q, success, ...}]}
  bool rebuilt = false;
};

EvalStageResult run_eval_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                               const std::filesystem::path& grasp_file, bool filter_mode, int jobs, bool force = false,
                               double perturb_wrist_m = 0);

}  // namespace funco
