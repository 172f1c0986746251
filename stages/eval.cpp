#include "stages/eval.hpp"

#include <cmath>
#include <map>

#include "datasets/grasps/text_io.hpp"
#include "eval/metrics.hpp"
#include "eval/perturb.hpp"
#include "eval/simulator.hpp"
#include "pipeline/core/cache.hpp"
#include "pipeline/core/io.hpp"
#include "stages/simulate.hpp"
#include "stages/grasp_files.hpp"

namespace funco {

namespace fs = std::filesystem;
static constexpr int kStageVersion = 2;  // 2: validate mode runs every grasp (no start-penetration rejection)

namespace {

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json result_json(const grasps::GraspRecord& g, const eval::SimResult& r) {
  Eigen::Quaterniond quat(g.T_w.linear());
  const auto& p = r.final_position;
  return {{"hand", g.hand}, {"object", g.object}, {"method", g.method},
          {"t", {g.T_w.translation().x(), g.T_w.translation().y(), g.T_w.translation().z()}},
          {"quat_wxyz", {quat.w(), quat.x(), quat.y(), quat.z()}},
          {"q", std::vector<double>(g.q.data(), g.q.data() + g.q.size())},
          {"success", r.success}, {"failure", r.failure}, {"displacement_m", num(r.displacement)}, {"ballistic_from_s", num(r.ballistic_from)},
          {"closing_displacement_m", num(r.closing_displacement)},
          {"final_position_m", {num(p.x()), num(p.y()), num(p.z())}},
          {"start_penetration_m", r.start_penetration},
          {"start_penetration_link", r.start_penetration_link}, {"links_in_contact", r.links_in_contact},
          {"contacts_final", r.contacts_final}, {"cpu_s", r.cpu_seconds}};
}

}  // namespace

EvalStageResult run_eval_stage(const fs::path& cache_root, const fs::path& data_dir, const fs::path& grasp_file,
                               bool filter_mode, int jobs, bool force, double perturb_wrist_m) {
  if (!std::isfinite(perturb_wrist_m) || perturb_wrist_m < 0)
    throw InputError(grasp_file.string() + ": wrist perturbation must be a finite distance >= 0");
  auto records = eval::perturb_wrists(read_hand_grasps(grasp_file, data_dir), perturb_wrist_m);
  if (records.empty()) throw InputError(grasp_file.string() + ": no grasps");
  // Key: everything the simulation depends on, cheap to compute before simulating.
  eval::SimOptions opt;
  opt.filter_mode = filter_mode;
  nlohmann::json key = {{"grasps", hex64(hash_file(grasp_file))}, {"filter", filter_mode}, {"simulator", eval::kSimulatorVersion}, {"hands", nlohmann::json::object()},
                        {"objects", nlohmann::json::object()}};
  for (auto& r : records) {
    if (!key["hands"].contains(r.hand)) key["hands"][r.hand] = hand_key(data_dir, r.hand);
    if (!key["objects"].contains(r.object)) key["objects"][r.object] = object_key(data_dir, r.object);
  }
  if (perturb_wrist_m > 0) key["perturb_wrist_m"] = perturb_wrist_m;  // absent at 0: earlier results stay fresh
  StageCache cache(cache_root, "eval", kStageVersion);
  std::string item = grasp_file.stem().string() + "." + key["grasps"].get<std::string>().substr(0, 8) +
                     (filter_mode ? ".filter" : ".validate") +
                     (perturb_wrist_m > 0 ? ".wrist" + std::to_string(perturb_wrist_m) : "");
  fs::path out = cache.path(item, ".json");
  if (!force && cache.fresh(item, key)) {
    auto doc = nlohmann::json::parse(read_file(out), nullptr, false);
    if (!doc.is_discarded()) return {doc, false};
  }

  std::vector<eval::SimResult> results = simulate_records(cache_root, data_dir, records, grasp_file.string(), opt, jobs);

  std::vector<std::string> hand_of, object_of;
  for (auto& r : records) hand_of.push_back(r.hand), object_of.push_back(r.object);
  auto summary = eval::summarize_success(hand_of, object_of, results);
  auto strict = eval::summarize_success(hand_of, object_of, results, opt.filter_start_penetration);
  nlohmann::json doc = {{"grasps", grasp_file.string()}, {"mode", filter_mode ? "filter" : "validate"},
                        {"count", records.size()}, {"perturb_wrist_m", perturb_wrist_m},
                        {"mean_success_over_hands", summary.mean_over_hands},
                        {"start_rule_m", opt.filter_start_penetration},
                        {"mean_success_over_hands_start_rule", strict.mean_over_hands},
                        {"per_hand", nlohmann::json::object()}, {"per_hand_object", nlohmann::json::array()},
                        {"results", nlohmann::json::array()}};
  for (size_t i = 0; i < records.size(); ++i) doc["results"].push_back(result_json(records[i], results[i]));
  for (auto& [hand, rate] : summary.per_hand) {
    std::vector<Pose> T;
    std::vector<Eigen::VectorXd> q;
    std::vector<eval::SimResult> rs;
    for (size_t i = 0; i < records.size(); ++i)
      if (records[i].hand == hand) T.push_back(Pose::from(records[i].T_w)), q.push_back(records[i].q), rs.push_back(results[i]);
    doc["per_hand"][hand] = {{"success", rate}, {"diversity", num(eval::diversity(T, q, rs))}};
  }
  for (auto& [ho, rate] : summary.per_hand_object)
    doc["per_hand_object"].push_back({{"hand", ho.first}, {"object", ho.second}, {"grasps", rate.grasps}, {"successes", rate.successes}});
  auto dq = eval::displacement_quantiles(results);
  doc["displacement_m"] = {{"n", dq.n}, {"p10", num(dq.p10)}, {"median", num(dq.median)}, {"p90", num(dq.p90)}, {"max", num(dq.max)}};
  write_file_atomic(out, doc.dump(1) + "\n");
  cache.commit(item, key, {out});
  return {doc, true};
}

}  // namespace funco
