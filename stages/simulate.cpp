#include "stages/simulate.hpp"

#include <algorithm>
#include <map>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/object/object_cache.hpp"
#include "pipeline/core/error.hpp"
#include "datasets/synth/demo_object.hpp"
#include "pipeline/core/cache.hpp"
#include "pipeline/core/io.hpp"
#include "eval/mujoco_sim.hpp"

namespace funco {

namespace fs = std::filesystem;

object::ObjectModel object_model(const fs::path& cache_root, const fs::path& data_dir, const std::string& object) {
  if (!eval::is_analytic_object(object)) return object::load_object(cache_root, data_dir, object);
  return synth::demo_object(object.substr(6));  // the sizes of eval::make_demo_shape
}

nlohmann::json hand_key(const fs::path& data_dir, const std::string& hand) {
  if (parse_hand_name(hand).base == "parametric") return hand;
  fs::path ann = annotation_path(hand);
  return {hex64(hash_file(ann)), hex64(hash_file(resolve_urdf(data_dir, load_annotation(ann).urdf, ann.string())))};
}

nlohmann::json object_key(const fs::path& data_dir, const std::string& object) {
  if (eval::is_analytic_object(object)) return object;
  return object::object_cache_key(object::find_object(data_dir, object).mesh_path, {});
}

eval::ConvexPieces object_pieces(const fs::path& cache_root, const fs::path& data_dir, const std::string& object,
                                 const eval::ContactShape& shape) {
  StageCache cache(cache_root, "decomposition", eval::kDecompositionVersion);
  const nlohmann::json key = {{"object", object_key(data_dir, object)}};
  const fs::path out = cache.path(object);
  if (cache.fresh(object, key)) return eval::load_pieces(out);
  auto pieces = eval::convex_decomposition(shape);
  eval::save_pieces(out, pieces);
  cache.commit(object, key, {out});
  return pieces;
}

std::vector<eval::SimResult> simulate_records(const fs::path& cache_root, const fs::path& data_dir,
                                              const std::vector<grasps::GraspRecord>& records, const std::string& where,
                                              const eval::SimOptions& opt, int jobs, const std::string& engine,
                                              size_t first_record) {
  eval::check_engine(engine);
  std::map<std::pair<std::string, std::string>, std::vector<size_t>> groups;  // (hand, object) -> records
  for (size_t i = 0; i < records.size(); ++i) groups[{records[i].hand, records[i].object}].push_back(i);
  std::vector<eval::SimResult> results(records.size());
  std::map<std::string, LoadedHand> hands;
  for (auto& [ho, idx] : groups) {
    const auto& [hand, object] = ho;
    if (!hands.count(hand)) hands.emplace(hand, load_hand(data_dir, hand));
    const LoadedHand& h = hands.at(hand);
    auto shape = eval::object_shape(cache_root, data_dir, object);
    std::unique_ptr<eval::GraspEngine> sim;
    if (engine == "mujoco")
      sim = std::make_unique<eval::MujocoSimulator>(h.model, h.functional, shape,
                                                    object_pieces(cache_root, data_dir, object, *shape), opt);
    else
      sim = std::make_unique<eval::GraspSimulator>(h.model, h.functional, shape, opt);
    std::vector<eval::GraspInput> in;
    for (size_t i : idx) {
      if (records[i].q.size() != h.model.dof())
        fail_input(where, "record " + std::to_string(first_record + i + 1) + ": hand '" + hand + "' has " +
                              std::to_string(h.model.dof()) + " joints, the record gives " +
                              std::to_string(records[i].q.size()));
      // Joints far outside their limits are not a pose of this hand (the simulator clamps, which would hide it).
      for (int d = 0; d < h.model.dof(); ++d) {
        const double lo = h.model.lower[d], hi = h.model.upper[d], slack = std::max(0.5, 0.5 * (hi - lo));
        if (records[i].q[d] < lo - slack || records[i].q[d] > hi + slack)
          fail_input(where, "record " + std::to_string(first_record + i + 1) + ": joint '" + h.model.dof_names[size_t(d)] + "' = " +
                                std::to_string(records[i].q[d]) + " is far outside its limits [" + std::to_string(lo) +
                                ", " + std::to_string(hi) + "]");
      }
      in.push_back({Pose::from(records[i].T_w), records[i].q});
    }
    auto r = eval::evaluate_grasps(*sim, in, jobs, hand + "/" + object + (engine == "simbody" ? "" : " (" + engine + ")"));
    for (size_t k = 0; k < idx.size(); ++k) results[idx[k]] = r[k];
  }
  return results;
}

}  // namespace funco
