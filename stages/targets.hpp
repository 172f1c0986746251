#pragma once
// `targets` stage: grasp records -> per-grasp part poses (GraspTarget, docs/design.md §6) via FK and the functional
// parts, cached per (grasp file, hand). x0 is formed from them at training time against a reference pose.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "datasets/grasps/record.hpp"
#include "models/hand/targets.hpp"
#include "stages/grasp_files.hpp"

namespace funco {

struct TargetSet {
  std::string hand;
  std::vector<std::string> objects;   // distinct objects of the hand's grasps
  std::vector<double> object_scales;  // per object (m), docs/design.md §6 normalisation
  std::vector<int> object_of;         // per grasp: index into objects
  std::vector<GraspTarget> targets;   // per grasp
  bool rebuilt = false;
};

using ObjectScaleFn = std::function<double(const std::string& object)>;

// One TargetSet per hand present in the grasp file (in order of first appearance). `hand_options`: the parts the
// poses are of (the ablations' --no-fpa/--no-cfa); an ablated set is its own item ("<file>.<hash>.allegro.nofpa").
std::vector<TargetSet> run_targets_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                         const std::filesystem::path& grasp_file, const ObjectScaleFn& object_scale,
                                         bool force = false, const FunctionalOptions& hand_options = {});
// The same on a grasp file already read (read_grasp_file), keyed on the hash of the bytes it was parsed from.
std::vector<TargetSet> run_targets_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                         const GraspFile& file, const ObjectScaleFn& object_scale, bool force = false,
                                         const FunctionalOptions& hand_options = {});

// Round trip of the representation (docs/design.md §6, §11) without a model: each of up to `max_grasps` targets
// (evenly strided; 0 = all) → x0 against a reference drawn per grasp from `seed` → the generator's IK → a grasp
// record (method "targets+ik"). Simulating those against the originals measures how much of a hand's data the
// state + IK can represent: the ceiling of a perfect denoiser. `ik_rms` (optional) gets each solve's fit (m).
std::vector<grasps::GraspRecord> realise_targets(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                                 const TargetSet& t,
                                                 int max_grasps, uint64_t seed, std::vector<double>* ik_rms = nullptr);

void save_target_set(const std::filesystem::path& path, const TargetSet& t);
TargetSet load_target_set(const std::filesystem::path& path);  // CorruptCache on damage

}  // namespace funco
