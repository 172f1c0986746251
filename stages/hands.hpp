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

// The tensors of one hand as training saw them: from the hands stage for a registered hand or `parametric`, built
// directly for an annotation given as a .yaml path (not a cache item). `fh` is the hand's functional parts under the
// options wanted (its options pick the cache item, e.g. "allegro.nofpa"); a cache miss builds from `model` and `fh`
// instead of loading the hand again.
HandTensors stage_hand_tensors(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                               const std::string& hand, const HandModel& model, const FunctionalHand& fh);
// The same for a loaded hand, under the options it was loaded with.
HandTensors stage_hand_tensors(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                               const std::string& hand, const LoadedHand& loaded);

// Builds (or loads from the cache) the tensors of each hand, in parallel over hands.
std::vector<HandsStageResult> run_hands_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                              const std::vector<std::string>& hands, const FunctionalOptions& opt,
                                              int jobs, bool force = false);

}  // namespace funco
