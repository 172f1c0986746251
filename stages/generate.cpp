#include "stages/generate.hpp"

#include "stages/hands.hpp"
#include "stages/simulate.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <cmath>
#include <optional>
#include <sstream>

#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "datasets/synth/synthesizer.hpp"
#include "datasets/object/object_cache.hpp"
#include "models/funco/checkpoint.hpp"
#include "models/funco/object_input.hpp"
#include "models/funco/realiser.hpp"
#include "models/nn/kernels.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/parallel.hpp"
#include "pipeline/core/progress.hpp"
#include "pipeline/dist/distributed.hpp"
#include "stages/grasp_files.hpp"

namespace funco {

nlohmann::json GenerateResult::to_json() const {
  const double n = std::max<double>(1, double(grasps.size()));
  const IkFitSummary fit = summarise_ik_fit(ik_rms);
  return {{"grasps", int64_t(grasps.size())},
          {"cloud_points", cloud_points},
          {"object_scale", object_scale},
          {"representation", {{"fpa", representation.fpa}, {"cfa", representation.cfa}}},
          {"ik_rms_mean_m", fit.mean},
          {"ik_rms_max_m", fit.max},
          {"seconds", {{"encode", timing.encode}, {"diffusion", timing.diffusion}, {"ik", timing.ik}}},
          {"seconds_per_grasp", {{"encode", timing.encode / n}, {"diffusion", timing.diffusion / n}, {"ik", timing.ik / n},
                                 {"total", (timing.encode + timing.diffusion + timing.ik) / n}}}};
}

nn::Tensor read_point_cloud(const fs::path& path) {
  std::string text = read_file(path);
  std::istringstream in(text);
  std::string line;
  std::vector<float> xyz;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
    for (char& c : line)
      if (c == ',' || c == ';' || c == '\t') c = ' ';
    std::istringstream ls(line);
    std::vector<double> v;
    std::string tok;
    while (ls >> tok) {
      char* end = nullptr;
      double d = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end) {
        if (xyz.empty() && v.empty()) goto next_line;  // header line (e.g. "x,y,z")
        fail_input(path.string(), "line " + std::to_string(lineno) + ": '" + tok + "' is not a number");
      }
      v.push_back(d);
    }
    if (v.empty()) continue;
    if (v.size() < 3) fail_input(path.string(), "line " + std::to_string(lineno) + ": expected x y z, got " + std::to_string(v.size()) + " values");
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(v[size_t(a)])) fail_input(path.string(), "line " + std::to_string(lineno) + ": non-finite coordinate");
      xyz.push_back(float(v[size_t(a)]));
    }
  next_line:;
  }
  if (xyz.size() / 3 < 64) fail_input(path.string(), "needs at least 64 points, has " + std::to_string(xyz.size() / 3));
  return nn::Tensor::from({int64_t(xyz.size() / 3), 3}, xyz);
}

fs::path default_model_checkpoint() { return fs::path(FUNCO_SOURCE_DIR) / "models" / "checkpoints" / "funco_cpu.ckpt"; }

static void check_options(const GenerateOptions& opt) {
  if (opt.n < 1) fail_input("--n", "must be at least 1");
  if (opt.best_of < 1) fail_input("--best-of", "must be at least 1");
  if (opt.best_of > 1 && opt.refinement == GenerateOptions::Refinement::none)
    fail_input("--best-of", "ranks refined grasps: give --refine or --clear too");
  if (opt.reclose && opt.refinement == GenerateOptions::Refinement::none)
    fail_input("--reclose", "ranks refined grasps: give --refine or --clear too");
  if (opt.object.empty() == opt.cloud.empty()) fail_input("--object/--cloud", "give exactly one of them");
}

struct GenerateSession::Impl {
  struct Hand {
    LoadedHand loaded;                      // default options: the refinement's synthesiser
    std::optional<FunctionalHand> ablated;  // the checkpoint's representation when it is not the default
    HandTensors tensors;
    std::unique_ptr<model::Generator> gen;
  };
  struct Object {
    std::optional<object::ObjectModel> model;  // with --object (its SDF serves --refine / --clear)
    nn::Tensor cloud;
    double scale = 0;
  };
  fs::path cache_root, data_dir, ckpt;
  int jobs = 0;
  model::LoadedFunco ck;
  std::map<std::string, std::unique_ptr<Hand>> hands;
  std::map<std::string, Object> objects;  // by --object name

  Hand& hand(const std::string& name) {
    auto& h = hands[name];
    if (!h) {
      auto fresh = std::make_unique<Hand>();
      fresh->loaded = load_hand(data_dir, name);
      if (ck.representation != model::Representation{})
        fresh->ablated = build_functional(fresh->loaded.model, fresh->loaded.annotation, ck.representation.options());
      const FunctionalHand& parts = fresh->ablated ? *fresh->ablated : fresh->loaded.functional;
      fresh->tensors = stage_hand_tensors(cache_root, data_dir, name, fresh->loaded.model, parts);
      fresh->gen = std::make_unique<model::Generator>(*ck.model, *ck.vqvae, fresh->loaded.model, parts, fresh->tensors);
      h = std::move(fresh);
    }
    return *h;
  }

  const Object& object(const std::string& name) {
    auto it = objects.find(name);
    if (it != objects.end()) return it->second;
    Object o;
    o.model = object_model(cache_root, data_dir, name);  // cached object or analytic shape
    o.cloud = model::strided_cloud(o.model->samples.points, ck.vqvae->config().num_points);
    o.scale = o.model->scale;
    return objects.emplace(name, std::move(o)).first->second;
  }

  Object cloud_object(const fs::path& file) const {
    nn::Tensor raw = read_point_cloud(file);
    Object o;
    for (int64_t i = 0; i < raw.size(0); ++i) {
      const float* p = raw.data() + i * 3;
      o.scale = std::max(o.scale, std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]));
    }
    if (!(o.scale > 1e-4)) fail_input(file.string(), "the cloud has no extent about the origin");
    std::vector<float> v(raw.data(), raw.data() + raw.numel());
    o.cloud = model::strided_cloud(v, ck.vqvae->config().num_points);
    return o;
  }
};

GenerateSession::GenerateSession(const fs::path& cache_root, const fs::path& data_dir, const fs::path& ckpt, int jobs)
    : impl_(std::make_unique<Impl>()) {
  impl_->cache_root = cache_root, impl_->data_dir = data_dir, impl_->ckpt = ckpt, impl_->jobs = jobs;
  nn::set_num_threads(jobs);
  impl_->ck = model::load_funco_checkpoint(ckpt);
}

GenerateSession::~GenerateSession() = default;

// "+bestK" for best_of = K > 1, then "+reclose": how the kept candidate was chosen.
static std::string selection_suffix(const GenerateOptions& o) {
  return (o.best_of > 1 ? "+best" + std::to_string(o.best_of) : "") + (o.reclose ? "+reclose" : "");
}

// Best of K: candidate i + k n (k < K) competes for slot i; the lowest energy wins.
static void keep_best(const std::vector<double>& energy, const GenerateOptions& opt, GenerateResult& r) {
  const size_t n = size_t(opt.n);
  std::vector<grasps::GraspRecord> kept;
  std::vector<double> kept_rms;
  for (size_t i = 0; i < n; ++i) {
    size_t pick = i;
    for (size_t c = i + n; c < r.grasps.size(); c += n)
      if (energy[c] < energy[pick]) pick = c;
    kept.push_back(std::move(r.grasps[pick]));
    kept.back().score = energy[pick];
    kept.back().method += selection_suffix(opt);
    kept_rms.push_back(r.ik_rms[pick]);
  }
  r.grasps = std::move(kept);
  r.ik_rms = std::move(kept_rms);
}

GenerateResult GenerateSession::run(const GenerateOptions& opt) {
  check_options(opt);
  if (opt.representation)
    model::require_representation(impl_->ckpt, impl_->ck.representation, *opt.representation,
                                  "leave --no-fpa/--no-cfa out (the hands follow the checkpoint) or give another --ckpt");
  Impl::Hand& hand = impl_->hand(opt.hand);
  Impl::Object from_cloud;
  const Impl::Object& obj = opt.object.empty() ? (from_cloud = impl_->cloud_object(opt.cloud)) : impl_->object(opt.object);
  const std::string name = !opt.name.empty() ? opt.name : !opt.object.empty() ? opt.object : "cloud+" + opt.cloud.stem().string();
  if (const int64_t T = impl_->ck.model->config().T; opt.sampling.steps != -1 && (opt.sampling.steps < 1 || opt.sampling.steps > T))
    fail_input("--ddim-steps", "must be 1 to the checkpoint's T = " + std::to_string(T) + ", not " + std::to_string(opt.sampling.steps));
  hand.gen->set_sampling(opt.sampling);
  model::Generated g = hand.gen->generate(obj.cloud, obj.scale, name, opt.n * opt.best_of, opt.seed);
  GenerateResult r;
  r.grasps = std::move(g.records);
  r.ik_rms = std::move(g.ik_rms);
  r.timing = g.timing;
  r.cloud_points = obj.cloud.size(0);
  r.object_scale = obj.scale;
  r.representation = impl_->ck.representation;
  if (opt.refinement != GenerateOptions::Refinement::none) {
    if (!obj.model) fail_input(refinement_suffix(opt.refinement).replace(0, 1, "--"), "needs --object (the object's SDF), not --cloud");
    auto t0 = std::chrono::steady_clock::now();
    // The default-weight synthesiser, built once: --refine's first LM and --best-of's ranking.
    std::optional<synth::GraspSynthesizer> full;
    if (opt.refinement == GenerateOptions::Refinement::full || opt.best_of > 1 || opt.reclose)
      full.emplace(hand.loaded.model, hand.loaded.functional, *obj.model, synth::SynthOptions{});
    if (opt.reclose) {
      const size_t m = r.grasps.size();
      r.grasps.resize(2 * m), r.ik_rms.resize(2 * m);
      parallel_for(m, impl_->jobs, [&](size_t i) { r.grasps[m + i] = full->reclose(r.grasps[i], kRecloseStandoffs); });
      std::copy_n(r.ik_rms.begin(), m, r.ik_rms.begin() + ptrdiff_t(m));
    }
    refine_grasps(hand.loaded, *obj.model, opt.refinement, r.grasps, impl_->jobs, full ? &*full : nullptr);
    if (r.grasps.size() > size_t(opt.n)) keep_best(grasp_energies(*full, r.grasps, impl_->jobs), opt, r);
    r.timing.ik += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (!opt.out.empty()) write_hand_grasps(opt.out, r.grasps, impl_->data_dir);
  return r;
}

GenerateOptions ours(GenerateOptions o) {
  o.refinement = GenerateOptions::Refinement::full;
  o.best_of = kOursBestOf;
  o.reclose = true;
  return o;
}

std::string refinement_suffix(GenerateOptions::Refinement r) {
  switch (r) {
    case GenerateOptions::Refinement::clear: return "+clear";
    case GenerateOptions::Refinement::full: return "+refine";
    default: return "";
  }
}

std::string method_suffix(const GenerateOptions& opt) {
  return refinement_suffix(opt.refinement) + selection_suffix(opt);
}

std::vector<double> grasp_energies(const synth::GraspSynthesizer& scorer, const std::vector<grasps::GraspRecord>& records,
                                   int jobs) {
  std::vector<double> energy(records.size());
  parallel_for(records.size(), jobs, [&](size_t i) {
    auto ws = scorer.energy().workspace();
    energy[i] = scorer.energy().evaluate(Pose::from(records[i].T_w), records[i].q, ws, false);
  });
  return energy;
}

void refine_grasps(const LoadedHand& hand, const object::ObjectModel& object, GenerateOptions::Refinement r,
                   std::vector<grasps::GraspRecord>& records, int jobs, const synth::GraspSynthesizer* full) {
  if (r == GenerateOptions::Refinement::none) return;
  // Both end with the clearing LM (no pull toward contacts), so what the contact term left inside is pushed out too.
  synth::SynthOptions clear_options;
  clear_options.weights.contact = clear_options.weights.force_closure = 0;
  const synth::GraspSynthesizer clear(hand.model, hand.functional, object, clear_options);
  std::optional<synth::GraspSynthesizer> own;
  const synth::GraspSynthesizer* first = nullptr;  // --refine's LM on the whole (default-weight) energy
  if (r == GenerateOptions::Refinement::full)
    first = full ? full : &own.emplace(hand.model, hand.functional, object, synth::SynthOptions{});
  // One pass per synthesiser: a thread's LM workspace belongs to one of them (alternating would rebuild it per grasp).
  if (first) parallel_for(records.size(), jobs, [&](size_t i) { records[i] = first->refine(records[i], kSurfaceRounds); });
  parallel_for(records.size(), jobs, [&](size_t i) {
    records[i] = clear.refine(records[i], kSurfaceRounds);
    records[i].method += refinement_suffix(r);
  });
}

GenerateResult run_generate_stage(const fs::path& cache_root, const fs::path& data_dir, const GenerateOptions& opt) {
  check_options(opt);  // before loading the checkpoint
  return GenerateSession(cache_root, data_dir, opt.ckpt, opt.jobs).run(opt);
}

GenerateSweepResult run_generate_sweep(const fs::path& cache_root, const fs::path& data_dir, GenerateOptions opt,
                                       const std::vector<std::string>& hands, const std::vector<std::string>& objects,
                                       const std::string& method) {
  const int64_t pairs = int64_t(hands.size() * objects.size());
  const auto [a, b] = dist::shard(pairs, dist::rank(), dist::size());
  std::vector<grasps::GraspRecord> mine;
  double t[3] = {0, 0, 0};
  if (b > a) {  // a rank without pairs loads nothing
    const uint64_t seed = opt.seed;
    GenerateSession session(cache_root, data_dir, opt.ckpt, opt.jobs);
    Progress bar("generate", size_t(b - a));
    for (int64_t k = a; k < b; ++k) {
      opt.hand = hands[size_t(k) / objects.size()], opt.object = objects[size_t(k) % objects.size()];
      opt.cloud.clear(), opt.out.clear();
      opt.seed = hash64(opt.hand + "|" + opt.object + "|" + std::to_string(seed));
      GenerateResult r = session.run(opt);
      for (auto& rec : r.grasps) {
        if (!method.empty()) rec.method = method + method_suffix(opt);
        mine.push_back(std::move(rec));
      }
      t[0] += r.timing.encode, t[1] += r.timing.diffusion, t[2] += r.timing.ik;
      bar.tick();
    }
    bar.finish();
  }
  dist::allreduce_sum(t, 3);
  return {gather_records(mine), {t[0], t[1], t[2]}};
}

}  // namespace funco
