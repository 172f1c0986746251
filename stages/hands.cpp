#include "stages/hands.hpp"

#include <optional>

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

namespace {

// One hand of the stage: its cached tensors when the manifest matches, else built (from `model` and `fh` when the
// caller already holds the hand under `opt`, else loaded here) and committed.
HandsStageResult hand_tensors_item(StageCache& cache, const fs::path& data_dir, const std::string& name,
                                   const FunctionalOptions& opt, bool force, const HandModel* model = nullptr,
                                   const FunctionalHand* fh = nullptr) {
  std::string item = hand_item(name, opt);
  nlohmann::json key = {{"fpa", opt.fpa}, {"cfa", opt.cfa}, {"cloud_points", opt.cloud_points}, {"seed", opt.seed}};
  const HandName hn = parse_hand_name(name);
  if (hn.finger_scale != 1.0) key["finger_scale"] = hn.finger_scale;
  if (hn.base == "parametric") {
    key["source"] = hex64(hash64(parametric_hand_urdf({}) + parametric_hand_annotation({})));
  } else {
    fs::path ann = annotation_path(name);
    key["annotation"] = hex64(hash_file(ann));
    key["urdf"] = hex64(hash_file(resolve_urdf(data_dir, load_annotation(ann).urdf, ann.string())));
  }
  HandsStageResult r;
  r.hand = name;
  fs::path out = cache.path(item);
  if (!force && cache.fresh(item, key)) {
    try {
      r.tensors = load_hand_tensors(out);
      return r;
    } catch (const CorruptCache&) {  // fall through: rebuild
    }
  }
  std::optional<LoadedHand> own;
  if (!model) {
    own.emplace(load_hand(data_dir, name, opt));
    model = &own->model, fh = &own->functional;
  }
  r.tensors = make_hand_tensors(*model, *fh);
  r.rebuilt = true;
  save_hand_tensors(out, r.tensors);
  std::vector<fs::path> deps(model->mesh_files.begin(), model->mesh_files.end());
  cache.commit(item, key, {out}, deps);
  return r;
}

}  // namespace

HandTensors stage_hand_tensors(const fs::path& cache_root, const fs::path& data_dir, const std::string& hand,
                               const HandModel& model, const FunctionalHand& fh) {
  if (fs::path(hand).extension() == ".yaml") return make_hand_tensors(model, fh);
  StageCache cache(cache_root, "hands", kStageVersion);
  return std::move(hand_tensors_item(cache, data_dir, hand, fh.options, false, &model, &fh).tensors);
}

HandTensors stage_hand_tensors(const fs::path& cache_root, const fs::path& data_dir, const std::string& hand,
                               const LoadedHand& loaded) {
  return stage_hand_tensors(cache_root, data_dir, hand, loaded.model, loaded.functional);
}

std::vector<HandsStageResult> run_hands_stage(const fs::path& cache_root, const fs::path& data_dir,
                                              const std::vector<std::string>& hands, const FunctionalOptions& opt,
                                              int jobs, bool force) {
  StageCache cache(cache_root, "hands", kStageVersion);
  std::vector<HandsStageResult> results(hands.size());
  Progress progress("hands", hands.size());
  parallel_for(hands.size(), jobs, [&](size_t i) {
    results[i] = hand_tensors_item(cache, data_dir, hands[i], opt, force);
    progress.tick();
  });
  progress.finish();
  return results;
}

}  // namespace funco
