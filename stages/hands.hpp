#pragma once
// `hands` stage: functional-part tensors per hand, cached with a manifest (inputs: annotation, URDF, meshes).
#include <filesystem>
#include <string>
#include <vector>

#include "models/hand/hand_tensors.hpp"

namespace funco {

struct HandsStageResult {
  std::string hand;
  bool rebuilt = false;
  HandTensors tensors;
};

// Cache item name for a hand under the ablation options ("allegro", "allegro.nofpa", ...).
std::string hand_item(const std::string& hand, const FunctionalOptions& opt);

// Builds (or loads from the cache) the tensors of each hand, in parallel over hands.
std::vector<HandsStageResult> run_hands_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                              const std::vector<std::string>& hands, const FunctionalOptions& opt,
                                              int jobs, bool force = false);

}  // namespace funco
