#include "stages/eval.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <map>

#include "datasets/grasps/text_io.hpp"
#include "eval/convex_decomposition.hpp"
#include "eval/metrics.hpp"
#include "eval/perturb.hpp"
#include "eval/result_json.hpp"
#include "eval/simulator.hpp"
#include "pipeline/core/cache.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/dist/distributed.hpp"
#include "pipeline/dist/pack.hpp"
#include "stages/simulate.hpp"
#include "stages/grasp_files.hpp"

namespace funco {

namespace fs = std::filesystem;
static constexpr int kStageVersion = 3;  // 3: success = held and valid, success_protocol_only, penetration_mm

namespace {

nlohmann::json result_json(const grasps::GraspRecord& g, const eval::SimResult& r) {
  Eigen::Quaterniond quat(g.T_w.linear());
  nlohmann::json j = {{"hand", g.hand}, {"object", g.object}, {"method", g.method},
                      {"t", {g.T_w.translation().x(), g.T_w.translation().y(), g.T_w.translation().z()}},
                      {"quat_wxyz", {quat.w(), quat.x(), quat.y(), quat.z()}},
                      {"q", std::vector<double>(g.q.data(), g.q.data() + g.q.size())}};
  j.update(eval::result_json(r));
  return j;
}

// Success (valid and protocol-only), penetration and diversity per hand, and the overall figures, of one engine's
// results.
nlohmann::json verdicts_json(const std::vector<grasps::GraspRecord>& records, const std::vector<eval::SimResult>& results) {
  std::vector<std::string> hand_of, object_of;
  for (auto& r : records) hand_of.push_back(r.hand), object_of.push_back(r.object);
  auto summary = eval::summarize_success(hand_of, object_of, results);
  auto protocol = eval::summarize_success(hand_of, object_of, results, true);
  nlohmann::json doc = {{"success", summary.mean_over_hands}, {"success_protocol_only", protocol.mean_over_hands},
                        {"penetration_mm", eval::penetration_json(eval::penetration_stats(results))},
                        {"per_hand", nlohmann::json::object()}, {"per_hand_object", nlohmann::json::array()}};
  for (auto& [hand, rate] : summary.per_hand) {
    std::vector<Pose> T;
    std::vector<Eigen::VectorXd> q;
    std::vector<eval::SimResult> rs;
    for (size_t i = 0; i < records.size(); ++i)
      if (records[i].hand == hand) T.push_back(Pose::from(records[i].T_w)), q.push_back(records[i].q), rs.push_back(results[i]);
    doc["per_hand"][hand] = {{"success", rate}, {"success_protocol_only", protocol.per_hand.at(hand)},
                             {"penetration_mm", eval::penetration_json(eval::penetration_stats(rs))},
                             {"diversity", eval::finite_or_null(eval::diversity(T, q, rs))}};
  }
  for (auto& [ho, rate] : summary.per_hand_object)
    doc["per_hand_object"].push_back({{"hand", ho.first}, {"object", ho.second}, {"grasps", rate.grasps},
                                      {"successes", rate.successes}, {"held", protocol.per_hand_object.at(ho).successes}});
  return doc;
}

// Fraction of grasps on which two engines give the same verdict, on success (valid and held) and on held alone,
// overall and per hand.
nlohmann::json agreement_json(const std::vector<grasps::GraspRecord>& records, const std::vector<eval::SimResult>& a,
                              const std::vector<eval::SimResult>& b) {
  struct Count {
    size_t n = 0, success = 0, held = 0;
  };
  Count all;
  std::map<std::string, Count> per_hand;
  for (size_t i = 0; i < records.size(); ++i)
    for (Count* c : {&all, &per_hand[records[i].hand]}) {
      ++c->n;
      c->success += a[i].success == b[i].success;
      c->held += a[i].held == b[i].held;
    }
  auto rates = [](const Count& c) {
    return nlohmann::json{{"grasps", c.n}, {"success", double(c.success) / double(c.n)}, {"held", double(c.held) / double(c.n)}};
  };
  nlohmann::json out = rates(all);
  out["per_hand"] = nlohmann::json::object();
  for (auto& [hand, c] : per_hand) out["per_hand"][hand] = rates(c);
  return out;
}

// A SimResult's fields for the gather of the ranks' shares to rank 0 under mpirun (dist::gather_items); a new
// SimResult field must be added here.
template <class IO, class R>
void fields(IO& io, R& r) {
  io.raw(r.success), io.str(r.failure), io.raw(r.held), io.str(r.protocol_failure), io.raw(r.penetration);
  io.str(r.penetration_link), io.raw(r.penetration_object_side), io.raw(r.displacement), io.raw(r.closing_displacement);
  for (int i = 0; i < 3; ++i) io.raw(r.final_position[i]);
  for (int i = 0; i < 9; ++i) io.raw(r.final_rotation.data()[i]);
  io.raw(r.start_penetration), io.raw(r.contacts_after_closing), io.raw(r.links_in_contact), io.raw(r.contacts_final);
  io.raw(r.simulated_seconds), io.raw(r.cpu_seconds), io.raw(r.steps), io.raw(r.ballistic_from);
}

// One result per record, in record order. Under mpirun each rank simulates its contiguous share (dist::shard) with
// `jobs` threads and rank 0 gathers the shares in rank order, which is record order: rank 0 gets every result,
// the other ranks an empty vector. Each grasp is simulated on its own, so the results are the one-process ones.
std::vector<eval::SimResult> simulate_shares(const fs::path& cache_root, const fs::path& data_dir,
                                             const std::vector<grasps::GraspRecord>& records, const std::string& where,
                                             const eval::SimOptions& opt, int jobs, const std::string& engine,
                                             size_t first_record) {
  auto out = dist::on_shares(
      records,
      [&](const std::vector<grasps::GraspRecord>& part, size_t first) {
        return simulate_records(cache_root, data_dir, part, where, opt, jobs, engine, first_record + first);
      },
      [](auto& io, auto& r) { fields(io, r); });
  if (dist::is_root() && out.size() != records.size())
    throw std::runtime_error("eval: the ranks returned " + std::to_string(out.size()) + " results for " +
                             std::to_string(records.size()) + " grasps");
  return out;
}

// The results finished so far, per engine in o.engines order, of the run with this key: <item>.partial.bin in the
// cache, rewritten (atomically) after every chunk so that an interrupted run resumes where it stopped.
struct SavedResults {
  fs::path file;
  std::string key;
  std::vector<std::vector<eval::SimResult>> results;

  void save() const {
    BinWriter w;
    w.put_str(key);
    w.put<uint64_t>(results.size());
    for (auto& rs : results) {
      dist::Packer p;
      for (auto& r : rs) fields(p, r);
      w.put<uint64_t>(rs.size());
      w.put_str(p.bytes);
    }
    save_blob(file, "funco.eval.progress", 1, w.bytes());
  }
  // Those of a run with another key (or a damaged file) are not ours: start afresh.
  void load(size_t records) {
    try {
      const std::string payload = load_blob(file, "funco.eval.progress", 1);
      BinReader r(payload, file.string());
      if (r.get_str() != key || r.get<uint64_t>() != results.size()) return;
      for (auto& rs : results) {
        const uint64_t n = r.get<uint64_t>();
        const std::string bytes = r.get_str();
        dist::Unpacker u{bytes};
        while (!u.done()) fields(u, rs.emplace_back());
        if (rs.size() != n || n > records) throw CorruptCache(file.string() + ": result count mismatch");
      }
    } catch (const std::exception&) {
      for (auto& rs : results) rs.clear();
    }
  }
  size_t done() const {
    size_t n = 0;
    for (auto& rs : results) n += rs.size();
    return n;
  }
};

// Every engine's results for every record, continued from `progress` (rank 0's; the other ranks are told how far it
// got) in chunks of `chunk` records, each sharded over the ranks and saved by rank 0 when done.
void simulate_resumably(const fs::path& cache_root, const fs::path& data_dir, const std::vector<grasps::GraspRecord>& records,
                        const std::string& where, const eval::SimOptions& opt, int jobs,
                        const std::vector<std::string>& engines, size_t chunk, SavedResults& progress) {
  for (size_t e = 0; e < engines.size(); ++e) {
    uint64_t from = progress.results[e].size();
    dist::broadcast(&from, sizeof from);
    while (from < records.size()) {
      const size_t to = std::min(records.size(), size_t(from) + chunk);
      std::vector<grasps::GraspRecord> part(records.begin() + ptrdiff_t(from), records.begin() + ptrdiff_t(to));
      auto rs = simulate_shares(cache_root, data_dir, part, where, opt, jobs, engines[e], size_t(from));
      if (dist::is_root()) {
        progress.results[e].insert(progress.results[e].end(), rs.begin(), rs.end());
        if (to < records.size() || e + 1 < engines.size()) progress.save();
      }
      from = to;
    }
  }
}

}  // namespace

EvalStageResult run_eval_stage(const fs::path& cache_root, const fs::path& data_dir, const fs::path& grasp_file,
                               const EvalStageOptions& o) {
  if (!std::isfinite(o.perturb_wrist_m) || o.perturb_wrist_m < 0)
    throw InputError(grasp_file.string() + ": wrist perturbation must be a finite distance >= 0");
  if (o.engines.empty()) throw InputError("eval: no engine given");
  for (auto& e : o.engines) eval::check_engine(e);
  // Keyed on the hash of the bytes parsed: a file replaced meanwhile cannot key its results under another's hash.
  GraspFile file = read_grasp_file(grasp_file, data_dir);
  const uint64_t file_hash = file.hash;
  auto records = eval::perturb_wrists(std::move(file.records), o.perturb_wrist_m);
  if (records.empty()) throw InputError(grasp_file.string() + ": no grasps");
  // Key: everything the simulation depends on, cheap to compute before simulating.
  eval::SimOptions opt;
  opt.filter_mode = o.filter_mode;
  nlohmann::json key = {{"grasps", hex64(file_hash)}, {"filter", o.filter_mode}, {"simulator", eval::kSimulatorVersion},
                        {"hands", nlohmann::json::object()}, {"objects", nlohmann::json::object()}};
  for (auto& r : records) {
    if (!key["hands"].contains(r.hand)) key["hands"][r.hand] = hand_key(data_dir, r.hand);
    if (!key["objects"].contains(r.object)) key["objects"][r.object] = object_key(data_dir, r.object);
  }
  if (o.perturb_wrist_m > 0) key["perturb_wrist_m"] = o.perturb_wrist_m;  // absent at 0: earlier results stay fresh
  std::string engines_tag;
  if (o.engines != std::vector<std::string>{"simbody"}) {
    key["engines"] = o.engines;
    key["decomposition"] = eval::kDecompositionVersion;
    for (auto& e : o.engines) engines_tag += "." + e;
  }
  StageCache cache(cache_root, "eval", kStageVersion);
  std::string item = grasp_file.stem().string() + "." + key["grasps"].get<std::string>().substr(0, 8) +
                     (o.filter_mode ? ".filter" : ".validate") +
                     (o.perturb_wrist_m > 0 ? ".wrist" + std::to_string(o.perturb_wrist_m) : "") + engines_tag;
  fs::path out = cache.path(item, ".json");
  // Under mpirun rank 0 alone reads and writes the cache, and tells the others whether there is work; they return
  // an empty document.
  int fresh = 0;
  nlohmann::json cached;
  if (dist::is_root() && !o.force && cache.fresh(item, key)) {
    cached = nlohmann::json::parse(read_file(out), nullptr, false);
    fresh = !cached.is_discarded();
  }
  dist::broadcast(&fresh, sizeof fresh);
  if (fresh) return {dist::is_root() ? cached : nlohmann::json(), false};

  // Threads per rank: --jobs, else the cores shared by the ranks on this machine.
  const int jobs = dist::threads_per_rank(o.jobs);
  SavedResults progress{cache.path(item, ".partial.bin"), key.dump(), std::vector<std::vector<eval::SimResult>>(o.engines.size())};
  if (dist::is_root() && !o.force) progress.load(records.size());
  const size_t resumed = progress.done();
  // A chunk keeps every thread of every rank busy for a while; its end is a point to resume from.
  const size_t chunk = o.save_every > 0 ? o.save_every : std::max<size_t>(64, 8 * size_t(jobs) * size_t(dist::size()));
  simulate_resumably(cache_root, data_dir, records, grasp_file.string(), opt, jobs, o.engines, chunk, progress);
  if (!dist::is_root()) return {nlohmann::json(), true};
  const auto& results = progress.results;

  nlohmann::json doc = {{"grasps", grasp_file.string()}, {"mode", o.filter_mode ? "filter" : "validate"},
                        {"count", records.size()}, {"perturb_wrist_m", o.perturb_wrist_m},
                        {"max_penetration_m", opt.max_penetration}, {"engine", o.engines[0]},
                        {"results", nlohmann::json::array()}};
  doc.update(verdicts_json(records, results[0]));
  for (size_t i = 0; i < records.size(); ++i) {
    nlohmann::json r = result_json(records[i], results[0][i]);
    for (size_t e = 1; e < o.engines.size(); ++e) r["engines"][o.engines[e]] = eval::result_json(results[e][i]);
    doc["results"].push_back(std::move(r));
  }
  for (size_t e = 1; e < o.engines.size(); ++e) {
    nlohmann::json v = verdicts_json(records, results[e]);
    v.erase("per_hand_object");
    doc["engines"][o.engines[e]] = v;
    doc["agreement"][o.engines[e]] = agreement_json(records, results[0], results[e]);
  }
  auto dq = eval::displacement_quantiles(results[0]);
  doc["displacement_m"] = {{"n", dq.n}, {"p10", eval::finite_or_null(dq.p10)}, {"median", eval::finite_or_null(dq.median)},
                           {"p90", eval::finite_or_null(dq.p90)}, {"max", eval::finite_or_null(dq.max)}};
  write_file_atomic(out, doc.dump(1) + "\n");
  cache.commit(item, key, {out});
  std::error_code ec;
  fs::remove(progress.file, ec);  // the document holds it all now
  return {doc, true, resumed};
}

}  // namespace funco
