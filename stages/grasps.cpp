#include "stages/grasps.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <type_traits>

#include "datasets/grasps/text_io.hpp"
#include "datasets/object/split.hpp"
#include "eval/metrics.hpp"
#include "eval/perturb.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "datasets/object/object_cache.hpp"
#include "pipeline/core/cache.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/progress.hpp"
#include "pipeline/dist/distributed.hpp"
#include "pipeline/dist/pack.hpp"
#include "stages/simulate.hpp"
#include "stages/grasp_files.hpp"

namespace funco {

namespace fs = std::filesystem;
static constexpr int kStageVersion = 1;

fs::path default_grasp_set() { return fs::path(FUNCO_SOURCE_DIR) / "datasets" / "synthesised" / "train.fgs"; }

static eval::SimOptions filter_options() {
  eval::SimOptions o;
  o.filter_mode = true;
  return o;
}

std::vector<grasps::GraspRecord> filter_grasps(const fs::path& cache_root, const fs::path& data_dir,
                                               const std::vector<grasps::GraspRecord>& records, const std::string& where,
                                               int jobs, std::vector<eval::SimResult>* results, const RobustMargin& margin,
                                               size_t first_record) {
  if (!std::isfinite(margin.wrist_m) || margin.wrist_m < 0 || margin.trials < 1)
    throw InputError(where + ": robust margin needs a finite wrist distance >= 0 and trials >= 1");
  auto r = simulate_records(cache_root, data_dir, records, where, filter_options(), jobs, "simbody", first_record);
  std::vector<char> holds(records.size());
  for (size_t i = 0; i < records.size(); ++i) holds[i] = r[i].success;
  for (int t = 1; margin.wrist_m > 0 && t <= margin.trials; ++t) {
    auto moved = eval::perturb_wrists(records, margin.wrist_m, uint64_t(t), first_record);
    std::vector<grasps::GraspRecord> probes;
    std::vector<size_t> index;
    for (size_t i = 0; i < records.size(); ++i)
      if (holds[i]) probes.push_back(std::move(moved[i])), index.push_back(i);
    auto pr = simulate_records(cache_root, data_dir, probes, where + " (robust trial " + std::to_string(t) + ")",
                               filter_options(), jobs);
    for (size_t k = 0; k < probes.size(); ++k)
      if (!pr[k].success) holds[index[k]] = 0;
  }
  std::vector<grasps::GraspRecord> kept;
  for (size_t i = 0; i < records.size(); ++i)
    if (holds[i]) kept.push_back(records[i]);
  if (results) *results = std::move(r);
  return kept;
}

// The per-pair entries of a set the stage wrote, for the pairs filtered into `kept`: survivors recounted, each marked
// as filtered under this simulator (what run_grasps_stage needs to carry the pair over).
static nlohmann::json carried_stage_pairs(const grasps::GraspSetManifest& input, const std::vector<grasps::GraspRecord>& kept,
                                          const std::set<std::string>& done) {
  nlohmann::json out = nlohmann::json::array();
  const auto pairs = input.extra.find("pairs");
  if (pairs == input.extra.end() || !pairs->is_array()) return out;
  std::map<std::string, int> survivors;
  for (const auto& r : kept) ++survivors[r.hand + "/" + r.object];
  for (auto p : *pairs) {
    if (!p.is_object()) continue;
    const std::string pair = p.value("hand", "") + "/" + p.value("object", "");
    if (!done.count(pair)) continue;
    p["survivors"] = survivors[pair];
    p["filtered_under_simulator"] = eval::kSimulatorVersion;
    out.push_back(std::move(p));
  }
  return out;
}

static fs::path partial_path(const fs::path& out) { return out.parent_path() / (out.stem().string() + ".partial.fgs"); }

// filter_grasps over the mpirun ranks: each filters its contiguous share of `records` (dist::shard; record numbers
// and wrist probes as in the whole list, so the verdicts are the one-process ones) and rank 0 gets the survivors in
// input order, the other ranks none. One process: filter_grasps itself.
static std::vector<grasps::GraspRecord> filter_shares(const fs::path& cache_root, const fs::path& data_dir,
                                                      const std::vector<grasps::GraspRecord>& records,
                                                      const std::string& where, int jobs, const RobustMargin& margin) {
  return dist::on_shares(
      records,
      [&](const std::vector<grasps::GraspRecord>& part, size_t first) {
        return filter_grasps(cache_root, data_dir, part, where, jobs, nullptr, margin, first);
      },
      [](auto& io, auto& r) { record_fields(io, r); });
}

namespace {

// What a partial file of `grasps --filter` holds: the survivors of its finished pairs, a prefix of the pair order.
struct FilterProgress {
  std::vector<grasps::GraspRecord> kept;  // rank 0 only under mpirun
  std::set<std::string> done;             // "hand/object", on every rank
};

// Rank 0 reads the partial file when it was written for this very key (a damaged one starts again) and sends the
// finished pairs to the other ranks, which skip them too.
FilterProgress read_partial(const fs::path& partial, const nlohmann::json& key) {
  FilterProgress p;
  if (dist::is_root() && fs::exists(partial)) {
    try {
      auto set = grasps::read_grasp_set(partial);
      if (set.manifest.extra.value("key", nlohmann::json()) == key) {
        p.kept = std::move(set.records);
        p.done = set.manifest.extra.at("done").get<std::set<std::string>>();
      }
    } catch (const std::exception&) {
      p = FilterProgress{};
    }
  }
  std::string done = nlohmann::json(p.done).dump();
  dist::broadcast(done);
  p.done = nlohmann::json::parse(done).get<std::set<std::string>>();
  return p;
}

}  // namespace

nlohmann::json filter_grasp_file(const fs::path& cache_root, const fs::path& data_dir, const fs::path& file,
                                 const std::vector<std::string>& hands, const std::vector<std::string>& objects,
                                 const RobustMargin& margin, const fs::path& out, int jobs) {
  auto listed = [](const std::vector<std::string>& names, const std::string& n) {
    return names.empty() || std::find(names.begin(), names.end(), n) != names.end();
  };
  std::vector<std::string> order;  // "hand/object", first appearance
  std::map<std::string, std::vector<grasps::GraspRecord>> pairs;
  size_t selected = 0;
  GraspFile input = read_grasp_file(file, data_dir);  // keyed on the bytes parsed, not on a second read
  for (auto& r : input.records) {
    if (!listed(hands, r.hand) || !listed(objects, r.object)) continue;
    const std::string pair = r.hand + "/" + r.object;
    if (!pairs.count(pair)) order.push_back(pair);
    pairs[pair].push_back(std::move(r));
    ++selected;
  }
  const nlohmann::json key = {{"input_hash", hex64(input.hash)}, {"hands", hands},
                              {"objects", objects}, {"robust_wrist_m", margin.wrist_m},
                              {"robust_trials", margin.wrist_m > 0 ? margin.trials : 0},
                              {"simulator", eval::kSimulatorVersion}};
  auto manifest = [&](const nlohmann::json& extra) {
    grasps::GraspSetManifest m;
    m.generator = "funco grasps --filter";
    m.generator_version = "simulator " + std::to_string(eval::kSimulatorVersion);
    m.extra = extra;
    return m;
  };

  // Resume: a partial file for this very key holds the survivors of its finished pairs (a prefix of `order`).
  const fs::path partial = partial_path(out);
  auto [kept, done] = read_partial(partial, key);
  const size_t resumed = done.size();
  for (const auto& pair : order) {
    if (done.count(pair)) continue;
    // Errors name the pair: a record's number there counts within it, not within the file.
    auto k = filter_shares(cache_root, data_dir, pairs[pair], file.string() + " (" + pair + ")", jobs, margin);
    kept.insert(kept.end(), k.begin(), k.end());
    done.insert(pair);
    if (dist::is_root()) grasps::write_grasp_set(partial, kept, manifest({{"key", key}, {"done", done}}));
  }
  if (!dist::is_root()) return nullptr;  // rank 0 holds the survivors: it alone writes --out
  nlohmann::json summary = key;
  summary["input"] = file.string();
  summary["grasps"] = selected, summary["survivors"] = kept.size(), summary["pairs"] = order.size();
  summary["resumed_pairs"] = resumed;
  if (out.extension() == ".fgs") {
    nlohmann::json extra = summary;
    if (file.extension() == ".fgs") {
      auto carried = carried_stage_pairs(grasps::read_grasp_set_manifest(file), kept, done);
      if (!carried.empty()) extra["stage_pairs"] = std::move(carried);
    }
    grasps::write_grasp_set(out, kept, manifest(extra));
  } else
    write_hand_grasps(out, kept, data_dir);
  fs::remove(partial);
  summary["out"] = out.string();
  return summary;
}

namespace {

struct PairState {
  int rounds = 0, candidates = 0, attempts = 0;
  double synth_cpu = 0, filter_cpu = 0;
  nlohmann::json carried_from;  // see PairProgress
  std::vector<grasps::GraspRecord> survivors;
};

nlohmann::json state_json(const PairState& s) {
  nlohmann::json j = {{"rounds", s.rounds}, {"candidates", s.candidates}, {"attempts", s.attempts},
                      {"survivors", s.survivors.size()}, {"synth_cpu_s", s.synth_cpu}, {"filter_cpu_s", s.filter_cpu}};
  if (!s.carried_from.is_null()) j["carried_from"] = s.carried_from;
  return j;
}

// The counters of state_json (also those of pairs_json's entries).
void read_counters(const nlohmann::json& j, PairState& s) {
  s.rounds = j.at("rounds"), s.candidates = j.at("candidates"), s.attempts = j.at("attempts");
  s.synth_cpu = j.at("synth_cpu_s"), s.filter_cpu = j.at("filter_cpu_s");
  s.carried_from = j.value("carried_from", nlohmann::json());
}

// Keys that name the same hand, object, seed and round size: a pair whose rounds continue one another's numbering.
bool same_pair_run(const nlohmann::json& a, const nlohmann::json& b) {
  for (const char* f : {"hand", "object", "seed", "round"})
    if (a.value(f, nlohmann::json()) != b.value(f, nlohmann::json())) return false;
  return true;
}

synth::SynthOptions synth_options(const GraspsStageOptions& opt) {
  synth::SynthOptions so = opt.synth;
  so.jobs = opt.jobs;  // --jobs bounds synthesis as well as the filter
  return so;
}

// The committed state of one pair, or a fresh one when the cache is stale or damaged (then it is rebuilt).
PairState load_state(const StageCache& cache, const std::string& item, const nlohmann::json& key) {
  PairState s;
  if (!cache.fresh(item, key)) return s;
  try {
    auto j = nlohmann::json::parse(read_cache_file(cache.path(item, ".json")));
    auto set = grasps::read_grasp_set(cache.path(item, ".fgs"));
    read_counters(j, s);
    s.survivors = std::move(set.records);
    if (j.at("survivors").get<size_t>() != s.survivors.size()) return PairState{};
  } catch (const std::exception&) {
    return PairState{};
  }
  return s;
}

// Seeds `s` from a pair recorded in a resume set's manifest; false when there is none. A set the stage wrote
// resumes its pairs on an equal key. A stage set passed through `grasps --filter` under this simulator carries its
// pairs over even when the synthesiser or simulator differ (`stage_pairs`): the survivors are valid now, and the
// new rounds, numbered after the old ones so that no candidate repeats, use the current synthesiser. The old key
// is kept as carried_from.
bool resume_state(const grasps::GraspSet& set, const std::string& hand, const std::string& object,
                  const nlohmann::json& key, PairState& s) {
  auto pairs = set.manifest.extra.find("stage_pairs");
  const bool carried = pairs != set.manifest.extra.end();
  if (!carried) pairs = set.manifest.extra.find("pairs");
  if (pairs == set.manifest.extra.end() || !pairs->is_array()) return false;
  for (const auto& p : *pairs) {
    if (p.value("hand", "") != hand || p.value("object", "") != object) continue;
    const nlohmann::json old_key = p.value("key", nlohmann::json());
    if (carried ? p.value("filtered_under_simulator", -1) != eval::kSimulatorVersion || !same_pair_run(old_key, key)
                : old_key != key)
      continue;
    PairState r;
    read_counters(p, r);
    if (carried && r.carried_from.is_null()) r.carried_from = old_key;
    for (const auto& g : set.records)
      if (g.hand == hand && g.object == object) r.survivors.push_back(g);
    if (int(r.survivors.size()) != p.at("survivors").get<int>()) return false;
    s = std::move(r);
    return true;
  }
  return false;
}

std::vector<std::string> default_objects(const fs::path& data_dir, const std::string& split) {
  std::vector<std::string> out;
  for (const auto& e : object::read_split(data_dir))
    if (e.present && e.split == split) out.push_back(e.name);
  if (out.empty()) throw InputError(object::split_file(data_dir).string() + ": no present object in split '" + split + "'");
  return out;
}

// What every pair of the build shares.
struct BuildContext {
  const fs::path& cache_root;
  const fs::path& data_dir;
  const GraspsStageOptions& opt;
  const StageCache& cache;
  const grasps::GraspSet& resume;
  nlohmann::json synth_key;
};

// Commits a pair's state to the cache (after every round: an interruption loses at most one round).
void commit_pair(const BuildContext& c, const std::string& item, const nlohmann::json& key, const PairState& s) {
  grasps::GraspSetManifest m;
  m.generator = "funco grasps", m.generator_version = std::to_string(kStageVersion), m.seeds = {c.opt.seed};
  m.extra = {{"item", item}};
  write_grasp_set(c.cache.path(item, ".fgs"), s.survivors, m);
  write_file_atomic(c.cache.path(item, ".json"), state_json(s).dump(1));
  c.cache.commit(item, key, {c.cache.path(item, ".fgs"), c.cache.path(item, ".json")});
}

// Synthesises and filters rounds until the pair has its target or its candidates are spent.
void run_rounds(const BuildContext& c, const LoadedHand& h, const std::string& object, const std::string& item,
                const nlohmann::json& key, int target, PairState& s) {
  const GraspsStageOptions& opt = c.opt;
  auto model = object_model(c.cache_root, c.data_dir, object);
  synth::GraspSynthesizer synthesizer(h.model, h.functional, model, synth_options(opt));
  Progress bar(item + " grasps", size_t(target));
  bar.resume(std::min<size_t>(s.survivors.size(), size_t(target)));
  while (int(s.survivors.size()) < target && s.candidates < opt.max_candidates) {
    const uint64_t round_seed = hash64(item + "|" + std::to_string(opt.seed) + "|" + std::to_string(s.rounds));
    synth::SynthStats st;
    auto cands = synthesizer.generate(opt.round, round_seed, &st);
    s.synth_cpu += st.cpu_seconds;
    s.attempts += st.attempts;
    s.candidates += opt.round;  // a round counts in full, even when synthesis rejected some attempts
    ++s.rounds;
    std::vector<eval::SimResult> sims;
    auto kept = cands.empty() ? cands : filter_grasps(c.cache_root, c.data_dir, cands, item, opt.jobs, &sims);
    for (auto& r : sims) s.filter_cpu += r.cpu_seconds;
    const size_t before = s.survivors.size();
    s.survivors.insert(s.survivors.end(), kept.begin(), kept.end());
    bar.tick(std::min<size_t>(s.survivors.size(), size_t(target)) - std::min<size_t>(before, size_t(target)));
    commit_pair(c, item, key, s);
  }
  bar.finish();
}

// One hand x object pair: its committed state (else the resume set's), topped up to its target; its progress and
// survivors appended to `res`.
void build_pair(const BuildContext& c, const LoadedHand& h, const std::string& hand, const std::string& object,
                GraspsStageResult& res) {
  const GraspsStageOptions& opt = c.opt;
  const int target = opt.hand_target.count(hand) ? opt.hand_target.at(hand) : opt.target;
  const std::string item = hand + "." + object;
  nlohmann::json key = {{"hand", hand_key(c.data_dir, hand)}, {"object", object_key(c.data_dir, object)},
                        {"synth", c.synth_key}, {"synth_version", synth::kSynthVersion},
                        {"simulator_version", eval::kSimulatorVersion}, {"seed", opt.seed}, {"round", opt.round}};
  PairState s = load_state(c.cache, item, key);
  PairProgress p;
  p.hand = hand, p.object = object;
  p.key = key;
  try {
    p.resumed = s.rounds == 0 && resume_state(c.resume, hand, object, key, s);
  } catch (const nlohmann::json::exception& e) {
    fail_input(opt.resume_from.string(), "manifest entry of pair " + item + " is malformed: " + e.what());
  }
  if (p.resumed) commit_pair(c, item, key, s);
  if (!opt.cached_only && int(s.survivors.size()) < target && s.candidates < opt.max_candidates) {
    p.ran = true;
    run_rounds(c, h, object, item, key, target, s);
  }
  p.rounds = s.rounds, p.candidates = s.candidates, p.attempts = s.attempts, p.survivors = int(s.survivors.size());
  p.synth_cpu = s.synth_cpu, p.filter_cpu = s.filter_cpu;
  p.carried_from = s.carried_from;
  res.pairs.push_back(p);
  res.survivors.insert(res.survivors.end(), s.survivors.begin(), s.survivors.end());
}

// A json value as its text (nlohmann prints numbers so that they read back the same).
template <class IO, class J>
void json_field(IO& io, J& j) {
  if constexpr (std::is_const_v<J>) {
    io.str(j.dump());
  } else {
    std::string text;
    io.str(text);
    j = nlohmann::json::parse(text);
  }
}

// A PairProgress's fields for the gather to rank 0 (dist::gather_items); a new field must be added here.
template <class IO, class P>
void pair_fields(IO& io, P& p) {
  io.str(p.hand), io.str(p.object), io.raw(p.rounds), io.raw(p.candidates), io.raw(p.attempts), io.raw(p.survivors);
  io.raw(p.synth_cpu), io.raw(p.filter_cpu), io.raw(p.ran), io.raw(p.resumed);
  json_field(io, p.key), json_field(io, p.carried_from);
}

}  // namespace

GraspsStageResult run_grasps_stage(const fs::path& cache_root, const fs::path& data_dir, const GraspsStageOptions& opt) {
  if (opt.round < 1 || opt.max_candidates < 1 || opt.target < 0)
    throw InputError("grasps: --round and --max-candidates must be >= 1, --target >= 0");
  std::vector<std::string> hands = opt.hands.empty() ? hand_split().seen : opt.hands;
  std::vector<std::string> objects = opt.objects.empty() ? default_objects(data_dir, opt.split) : opt.objects;
  StageCache cache(cache_root, "grasps", kStageVersion);
  grasps::GraspSet resume;
  if (!opt.resume_from.empty() && fs::exists(opt.resume_from)) resume = grasps::read_grasp_set(opt.resume_from);
  const BuildContext c{cache_root, data_dir, opt, cache, resume, synth::options_json(opt.synth)};
  std::map<std::string, LoadedHand> loaded;  // every hand, so that a bad one stops the run before any work
  for (const auto& hand : hands) loaded.emplace(hand, load_hand(data_dir, hand));
  // Object-major, so that an interrupted run has touched every hand. Under mpirun each rank builds its contiguous
  // share of the pairs; each pair depends on its own key and seeds alone, so the shares are the one-process pairs.
  const int64_t n = int64_t(hands.size() * objects.size());
  const auto [a, b] = dist::shard(n, dist::rank(), dist::size());
  GraspsStageResult mine;
  for (int64_t k = a; k < b; ++k) {
    const std::string& hand = hands[size_t(k) % hands.size()];
    build_pair(c, loaded.at(hand), hand, objects[size_t(k) / hands.size()], mine);
  }
  if (dist::size() == 1) return mine;
  GraspsStageResult all;
  all.pairs = dist::gather_items(mine.pairs, [](auto& io, auto& p) { pair_fields(io, p); });
  all.survivors = gather_records(mine.survivors);
  return all;
}

nlohmann::json pairs_json(const GraspsStageResult& res) {
  nlohmann::json pairs = nlohmann::json::array();
  for (auto& p : res.pairs) {
    pairs.push_back({{"hand", p.hand}, {"object", p.object}, {"rounds", p.rounds}, {"candidates", p.candidates},
                     {"attempts", p.attempts}, {"survivors", p.survivors}, {"synth_cpu_s", p.synth_cpu},
                     {"filter_cpu_s", p.filter_cpu}, {"key", p.key}});
    if (!p.carried_from.is_null()) pairs.back()["carried_from"] = p.carried_from;
  }
  return pairs;
}

void write_stage_grasp_set(const fs::path& out, const GraspsStageResult& res, const GraspsStageOptions& opt,
                           const fs::path& data_dir) {
  if (out.extension() != ".fgs") return write_hand_grasps(out, res.survivors, data_dir);
  grasps::GraspSetManifest m;
  m.generator = "funco grasps --build";
  m.generator_version = "grasps stage " + std::to_string(kStageVersion) + ", synth " + std::to_string(synth::kSynthVersion) +
                        ", simulator " + std::to_string(eval::kSimulatorVersion);
  m.seeds = {opt.seed};
  m.extra = {{"split", opt.split}, {"target", opt.target}, {"hand_target", opt.hand_target}, {"round", opt.round},
             {"max_candidates", opt.max_candidates}, {"synth_options", synth::options_json(opt.synth)},
             {"pairs", pairs_json(res)}};
  grasps::write_grasp_set(out, res.survivors, m);
}

std::vector<grasps::GraspRecord> synthesize_candidates(const fs::path& cache_root, const fs::path& data_dir,
                                                       const GraspsStageOptions& opt, int n) {
  std::vector<std::string> hands = opt.hands.empty() ? hand_split().seen : opt.hands;
  std::vector<std::string> objects = opt.objects.empty() ? default_objects(data_dir, opt.split) : opt.objects;
  std::vector<grasps::GraspRecord> out;
  Progress bar("candidates", hands.size() * objects.size());
  for (const auto& hand : hands) {
    LoadedHand h = load_hand(data_dir, hand);
    for (const auto& object : objects) {
      auto model = object_model(cache_root, data_dir, object);
      synth::GraspSynthesizer synthesizer(h.model, h.functional, model, synth_options(opt));
      auto c = synthesizer.generate(n, hash64(hand + "." + object + "|baseline|" + std::to_string(opt.seed)));
      out.insert(out.end(), c.begin(), c.end());
      bar.tick();
    }
  }
  bar.finish();
  return out;
}

nlohmann::json grasp_set_stats(const fs::path& data_dir, const std::vector<grasps::GraspRecord>& records) {
  std::map<std::string, std::string> split_of;
  if (!data_dir.empty())
    for (const auto& e : object::read_split(data_dir)) split_of[e.name] = e.split;
  std::map<std::string, std::vector<size_t>> by_hand;
  for (size_t i = 0; i < records.size(); ++i) by_hand[records[i].hand].push_back(i);
  nlohmann::json out = {{"total", records.size()}, {"hands", nlohmann::json::object()}};
  for (const auto& [hand, idx] : by_hand) {
    std::map<std::string, int> per_object, per_split;
    std::vector<Pose> T;
    std::vector<Eigen::VectorXd> q;
    for (size_t i : idx) {
      const auto& r = records[i];
      ++per_object[r.object];
      auto it = split_of.find(r.object);
      ++per_split[it == split_of.end() ? (eval::is_analytic_object(r.object) ? "shape" : "unknown") : it->second];
      T.push_back(Pose::from(r.T_w)), q.push_back(r.q);
    }
    std::vector<eval::SimResult> all(idx.size());
    for (auto& r : all) r.success = true;
    int min_count = idx.size() ? int(idx.size()) : 0;
    for (auto& [o, c] : per_object) min_count = std::min(min_count, c);
    const double div = eval::diversity(T, q, all);
    out["hands"][hand] = {{"grasps", idx.size()}, {"objects", per_object.size()}, {"min_per_object", min_count},
                          {"per_split", per_split}, {"per_object", per_object},
                          {"diversity", std::isfinite(div) ? nlohmann::json(div) : nlohmann::json(nullptr)}};
  }
  return out;
}

}  // namespace funco
