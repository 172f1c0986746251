#include "stages/targets.hpp"

#include <algorithm>
#include <array>
#include <map>

#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "models/funco/realiser.hpp"
#include "models/nn/tensor.hpp"
#include "pipeline/core/cache.hpp"
#include "pipeline/core/io.hpp"
#include "stages/hands.hpp"
#include "stages/grasp_files.hpp"

namespace funco {

static constexpr int kStageVersion = 1;
static constexpr uint32_t kFormat = 1;

void save_target_set(const fs::path& path, const TargetSet& t) {
  BinWriter w;
  w.put_str(t.hand);
  w.put<uint64_t>(t.objects.size());
  for (auto& o : t.objects) w.put_str(o);
  w.put_vec(t.object_scales);
  w.put_vec(t.object_of);
  w.put_vec(t.targets);
  save_blob(path, "targets", kFormat, w.bytes());
}

TargetSet load_target_set(const fs::path& path) {
  std::string payload = load_blob(path, "targets", kFormat);
  BinReader r(payload, path.string());
  TargetSet t;
  t.hand = r.get_str();
  uint64_t n = r.get<uint64_t>();
  if (n > payload.size()) throw CorruptCache(path.string() + ": object count out of range");
  for (uint64_t i = 0; i < n; ++i) t.objects.push_back(r.get_str());
  t.object_scales = r.get_vec<double>();
  t.object_of = r.get_vec<int>();
  t.targets = r.get_vec<GraspTarget>();
  if (t.object_scales.size() != n || t.object_of.size() != t.targets.size() || !r.at_end())
    throw CorruptCache(path.string() + ": inconsistent target set");
  for (int o : t.object_of)
    if (o < 0 || o >= int(n)) throw CorruptCache(path.string() + ": object index out of range");
  return t;
}

std::vector<TargetSet> run_targets_stage(const fs::path& cache_root, const fs::path& data_dir, const fs::path& grasp_file,
                                         const ObjectScaleFn& object_scale, bool force, const FunctionalOptions& hand_options) {
  return run_targets_stage(cache_root, data_dir, read_grasp_file(grasp_file, data_dir), object_scale, force, hand_options);
}

std::vector<TargetSet> run_targets_stage(const fs::path& cache_root, const fs::path& data_dir, const GraspFile& file,
                                         const ObjectScaleFn& object_scale, bool force, const FunctionalOptions& hand_options) {
  const fs::path& grasp_file = file.path;
  const std::vector<grasps::GraspRecord>& records = file.records;
  std::vector<std::string> hands;
  for (auto& r : records)
    if (std::find(hands.begin(), hands.end(), r.hand) == hands.end()) hands.push_back(r.hand);
  StageCache cache(cache_root, "targets", kStageVersion);
  const std::string file_hash = hex64(file.hash);
  run_hands_stage(cache_root, data_dir, hands, hand_options, 0);  // keys the targets on the hand build
  std::vector<TargetSet> out;
  for (size_t h = 0; h < hands.size(); ++h) {
    // The default options name the items as before the ablations, so existing caches stay valid; the tensors'
    // hash (whose bytes hold fpa and cfa) keys an item on the representation too.
    const std::string hand_tensors = hand_item(hands[h], hand_options);
    std::string item = grasp_file.stem().string() + "." + file_hash.substr(0, 8) + "." + hand_tensors;
    nlohmann::json key = {{"grasps", file_hash}, {"hand", hands[h]},
                          {"hand_tensors", hex64(hash_file(cache_root / "hands" / (hand_tensors + ".bin")))}};
    if (!force && cache.fresh(item, key)) {
      try {
        out.push_back(load_target_set(cache.path(item)));
        continue;
      } catch (const CorruptCache&) {
      }
    }
    LoadedHand hand = load_hand(data_dir, hands[h], hand_options);
    FkWorkspace ws(hand.model);
    TargetSet t;
    t.hand = hands[h];
    t.rebuilt = true;
    std::map<std::string, int> index;
    for (size_t i = 0; i < records.size(); ++i) {
      const auto& r = records[i];
      if (r.hand != hands[h]) continue;
      std::string where = grasp_file.string() + ": record " + std::to_string(i + 1);
      if (r.q.size() != hand.model.dof())
        fail_input(where, "hand '" + r.hand + "' has " + std::to_string(hand.model.dof()) + " joints, the record gives " +
                              std::to_string(r.q.size()));
      auto [it, added] = index.emplace(r.object, int(t.objects.size()));
      if (added) {
        double s = object_scale(r.object);
        if (!(s > 0)) fail_input(where, "object '" + r.object + "' has no positive scale");
        t.objects.push_back(r.object);
        t.object_scales.push_back(s);
      }
      t.object_of.push_back(it->second);
      t.targets.push_back(grasp_target(hand.model, hand.functional, Pose::from(r.T_w), r.q, ws));
    }
    save_target_set(cache.path(item), t);
    cache.commit(item, key, {cache.path(item)});
    out.push_back(std::move(t));
  }
  return out;
}

std::vector<grasps::GraspRecord> realise_targets(const fs::path& cache_root, const fs::path& data_dir, const TargetSet& t, int max_grasps, uint64_t seed,
                                                 std::vector<double>* ik_rms) {
  LoadedHand hand = load_hand(data_dir, t.hand);
  HandTensors tensors = stage_hand_tensors(cache_root, data_dir, t.hand, hand);  // the generator's
  PartRealiser realiser(hand.model, hand.functional, tensors);
  const size_t n = t.targets.size(), take = max_grasps > 0 ? std::min(n, size_t(max_grasps)) : n;
  std::vector<grasps::GraspRecord> out;
  nn::Rng rng(seed);
  std::array<float, kSlots * kStateDim> x0;
  for (size_t j = 0; j < take; ++j) {
    const size_t i = j * n / take;
    const int k = int(rng.randint(tensors.references));
    const double scale = t.object_scales[size_t(t.object_of[i])];
    target_to_x0(t.targets[i], tensors, k, scale, x0.data());
    double rms = 0;
    grasps::GraspRecord r = realiser.realise(x0.data(), k, scale, &rms);
    r.object = t.objects[size_t(t.object_of[i])];
    r.method = "targets+ik";
    r.seed = int64_t(seed);
    if (ik_rms) ik_rms->push_back(rms);
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace funco
