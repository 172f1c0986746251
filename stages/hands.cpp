#include "stages/hands.hpp"

#include "datasets/hand/hand_registry.hpp"
#include "datasets/hand/procedural.hpp"
#include "pipeline/core/cache.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/parallel.hpp"
#include "pipeline/core/progress.hpp"

namespace funco {

static constexpr int kStageVersion = 1;

std::string hand_item(const std::string& hand, const FunctionalOptions& opt) {
  return hand + (opt.fpa ? "" : ".nofpa") + (opt.cfa ? "" : ".nocfa");
}

HandTensors stage_hand_tensors(const fs::path& cache_root, const fs::path& data_dir, const std::string& hand,
                               const LoadedHand& loaded) {
  if (fs::path(hand).extension() == ".yaml") return make_hand_tensors(loaded.model, loaded.functional);
  return std::move(run_hands_stage(cache_root, data_dir, {hand}, {}, 1).front().tensors);
}

std::vector<HandsStageResult> run_hands_stage(const fs::path& cache_root, const fs::path& data_dir,
                                              const std::vector<std::string>& hands, const FunctionalOptions& opt,
                                              int jobs, bool force) {
  StageCache cache(cache_root, "hands", kStageVersion);
  std::vector<HandsStageResult> results(hands.size());
  Progress progress("hands", hands.size());
  parallel_for(hands.size(), jobs, [&](size_t i) {
    const std::string& name = hands[i];
    std::string item = hand_item(name, opt);
    nlohmann::json key = {{"fpa", opt.fpa}, {"cfa", opt.cfa}, {"cloud_points", opt.cloud_points}, {"seed", opt.seed}};
    if (name == "parametric") {
      key["source"] = hex64(hash64(parametric_hand_urdf({}) + parametric_hand_annotation({})));
    } else {
      fs::path ann = annotation_path(name);
      key["annotation"] = hex64(hash_file(ann));
      key["urdf"] = hex64(hash_file(resolve_urdf(data_dir, load_annotation(ann).urdf, ann.string())));
    }
    results[i].hand = name;
    fs::path out = cache.path(item);
    if (!force && cache.fresh(item, key)) {
      try {
        results[i].tensors = load_hand_tensors(out);
        progress.tick();
        return;
      } catch (const CorruptCache&) {  // fall through: rebuild
      }
    }
    LoadedHand h = load_hand(data_dir, name, opt);
    results[i].tensors = make_hand_tensors(h.model, h.functional);
    results[i].rebuilt = true;
    save_hand_tensors(out, results[i].tensors);
    std::vector<fs::path> deps(h.model.mesh_files.begin(), h.model.mesh_files.end());
    cache.commit(item, key, {out}, deps);
    progress.tick();
  });
  progress.finish();
  return results;
}

}  // namespace funco
