#pragma once
// `hands` stage: functional-part tensors per hand, cached with a manifest (inputs: annotation, URDF, meshes).
#include <filesystem>
#include <string>
#include <vector>

#include "datasets/hand/hand_registry.hpp"
#include "models/hand/hand_tensors.hpp"

namespace funco {

struct HandsStageResult {
  std::string hand;
  bool rebuilt = false;
  HandTensors tensors;
};

// Cache item name for a hand under the ablation options ("allegro", "allegro.nofpa", ...).
std::string hand_item(const std::string& hand, const FunctionalOptions& opt);

// The tensors of one loaded hand as training saw them: from the hands stage (default options) for a registered
// hand or `parametric`, built directly for an annotation given as a .yaml path (not a cache item). `loaded` must be
// the hand under default options; a cache miss builds from it instead of loading the hand again.
HandTensors stage_hand_tensors(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                               const std::string& hand, const LoadedHand& loaded);

// Builds (or loads from the cache) the tensors of each hand, in parallel over hands.
std::vector<HandsStageResult> run_hands_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                              const std::vector<std::string>& hands, const FunctionalOptions& opt,
                                              int jobs, bool force = false);

}  // namespace funco
