// `funco synth`: synthesised candidate grasps for one hand x object (datasets/synth, docs/synthesis.md),
// optionally run through the simulator's filter mode (only survivors are written then).
// `funco bench synth`: candidates per CPU-second and filtered grasps per CPU-hour per hand, against the crude
// approach seed of eval/grasp_seed.cpp measured in the same run.
#include <cstdio>
#include <filesystem>
#include <ctime>
#include <map>
#include <sstream>

#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "datasets/object/object_cache.hpp"
#include "datasets/synth/demo_object.hpp"
#include "datasets/synth/synthesizer.hpp"
#include "eval/grasp_seed.hpp"
#include "eval/simulator.hpp"
#include "models/hand/grasp_render.hpp"
#include "models/render/canvas.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/error.hpp"
#include "stages/grasp_files.hpp"

namespace funco::cli {
namespace {

std::shared_ptr<const object::ObjectModel> load_synth_object(const Globals& g, const std::string& name) {
  if (synth::is_demo_object(name)) return std::make_shared<const object::ObjectModel>(synth::demo_object(name));
  return std::make_shared<const object::ObjectModel>(object::load_object(g.cache_dir(), g.data_dir(), name));
}

struct FilterOutcome {
  std::vector<eval::SimResult> results;
  double cpu = 0;
  int survivors = 0;
  std::map<std::string, int> failures;
};

FilterOutcome run_filter(const HandModel& m, const FunctionalHand& fh, std::shared_ptr<const object::ObjectModel> obj,
                         const std::vector<grasps::GraspRecord>& recs, int jobs, const std::string& label) {
  eval::SimOptions so;
  so.filter_mode = true;
  eval::GraspSimulator sim(m, fh, std::make_shared<eval::GridShape>(obj), so);
  std::vector<eval::GraspInput> in;
  for (auto& r : recs) in.push_back({Pose::from(r.T_w), r.q});
  FilterOutcome out;
  out.results = eval::evaluate_grasps(sim, in, jobs, label);
  for (auto& r : out.results) {
    out.cpu += r.cpu_seconds;
    out.survivors += r.success;
    if (!r.success) ++out.failures[r.failure];
  }
  return out;
}

nlohmann::json stats_json(const synth::SynthStats& s) {
  return {{"attempts", s.attempts},
          {"accepted", s.accepted},
          {"rejected_approach", s.rejected_approach},
          {"rejected_penetration", s.rejected_penetration},
          {"rejected_start", s.rejected_start},
          {"rejected_self", s.rejected_self},
          {"rejected_no_contact", s.rejected_no_contact},
          {"rejected_opposition", s.rejected_opposition},
          {"rejected_palm", s.rejected_palm},
          {"cpu_s", s.cpu_seconds}};
}

Registrar reg("synth", "synthesise candidate grasps for a hand x object (--filter: keep simulator survivors)",
              [](CLI::App& sub, Globals& g) {
  static std::string hand = "parametric", object = "box", out;
  static int n = 20;
  static uint64_t seed = 1;
  static bool filter = false;
  static std::vector<std::string> sets;
  static std::string render_dir;
  static int renders = 3;
  sub.add_option("--hand", hand, "registered hand or 'parametric'");
  sub.add_option("--object", object, "object of the split (ycb+lemon) or box | sphere | cylinder");
  sub.add_option("--n", n, "candidates wanted")->check(CLI::Range(1, 100000));
  sub.add_option("--seed", seed, "seed (candidates are deterministic per seed and n)")->check(CLI::NonNegativeNumber);
  sub.add_option("--out", out, "grasp file to write (.csv, .jsonl, .fgs; docs/formats.md)");
  sub.add_option("--set", sets, "override an option, NAME=VALUE (SynthOptions field or energy weight name; counts are whole numbers up to 100000)");
  sub.add_option("--render", render_dir, "write PNGs of the first --renders written grasps into this folder");
  sub.add_option("--renders", renders, "grasps to render with --render")->check(CLI::Range(0, 1000));
  sub.add_flag("--filter", filter, "simulate in filter mode and write only the survivors");
  sub.callback([&g] {
    if (n < 1) throw InputError("synth: --n must be >= 1");
    synth::SynthOptions opt;  // --set first: a bad value is refused before the hand and object are loaded
    opt.jobs = g.jobs;
    for (auto& kv : sets) {
      auto eq = kv.find('=');
      if (eq == std::string::npos) throw InputError("synth: --set expects NAME=VALUE, got '" + kv + "'");
      double v = 0;
      try {
        v = std::stod(kv.substr(eq + 1));
      } catch (const std::exception&) {
        throw InputError("synth: --set " + kv + ": the value is not a number");
      }
      synth::set_option(opt, kv.substr(0, eq), v);
    }
    auto data = hand == "parametric" ? g.optional_data_dir() : g.data_dir();
    auto h = load_hand(data, hand);
    auto obj = load_synth_object(g, object);
    synth::GraspSynthesizer syn(h.model, h.functional, *obj, opt);
    synth::SynthStats st;
    auto recs = syn.generate(n, seed, &st);
    for (auto& r : recs) r.hand = hand;
    nlohmann::json res = {{"hand", hand}, {"object", obj->name}, {"seed", seed}, {"requested", n}, {"options", synth::options_json(opt)}, {"candidates", recs.size()},
                          {"synth", stats_json(st)},
                          {"acceptance", st.attempts ? double(st.accepted) / st.attempts : 0.0},
                          {"cpu_s_per_candidate", recs.empty() ? 0.0 : st.cpu_seconds / double(recs.size())}};
    std::ostringstream text;
    text << strprintf(
                  "%s on %s: %zu candidates from %d attempts (%.0f %%), %.3f CPU-s per candidate\n"
                  "  rejected: approach %d, penetration %d, start %d, self %d, no contact %d, opposition %d, palm %d\n",
                  hand.c_str(), obj->name.c_str(), recs.size(), st.attempts, 100.0 * st.accepted / std::max(1, st.attempts),
                  recs.empty() ? 0.0 : st.cpu_seconds / double(recs.size()), st.rejected_approach, st.rejected_penetration,
                  st.rejected_start, st.rejected_self, st.rejected_no_contact, st.rejected_opposition, st.rejected_palm);
    std::vector<grasps::GraspRecord> keep = recs;
    if (filter && !recs.empty()) {
      auto f = run_filter(h.model, h.functional, obj, recs, g.jobs, "filter");
      keep.clear();
      for (size_t i = 0; i < recs.size(); ++i)
        if (f.results[i].success) keep.push_back(recs[i]);
      double rate = double(f.survivors) / double(recs.size());
      double total_cpu = st.cpu_seconds + f.cpu;
      res["filter"] = {{"survivors", f.survivors}, {"rate", rate}, {"sim_cpu_s", f.cpu}, {"failures", f.failures},
                       {"filtered_per_cpu_hour", total_cpu > 0 ? 3600.0 * f.survivors / total_cpu : 0.0}};
      text << strprintf("  filter: %d of %zu survive (%.0f %%), %.3f sim CPU-s per candidate, %.0f filtered grasps per CPU-hour\n",
                        f.survivors, recs.size(), 100 * rate, f.cpu / double(recs.size()),
                        total_cpu > 0 ? 3600.0 * f.survivors / total_cpu : 0.0);
      for (auto& [why, count] : f.failures) text << "    " << why << ": " << count << "\n";
    }
    if (!out.empty()) {
      write_hand_grasps(out, keep, g.optional_data_dir());
      res["out"] = out;
      res["written"] = keep.size();
      text << "  wrote " << keep.size() << " grasps to " << out << "\n";
    }
    if (!render_dir.empty()) {
      std::filesystem::create_directories(render_dir);
      for (int k = 0; k < std::min<int>(renders, int(keep.size())); ++k) {
        const auto& r = keep[size_t(k)];
        std::string title = hand + " on " + obj->name + (filter ? " (survivor)" : "") + " seed " + std::to_string(*r.seed);
        auto file = render_dir + "/synth_" + hand + "_" + std::to_string(k) + ".png";
        write_png(file, render_grasp(h.model, Pose::from(r.T_w), r.q, obj->mesh.vertices, obj->mesh.triangles, title, 320,
                                     [&](const Eigen::Vector3d& x) { return obj->sdf.sdf(x); }));
        text << "  rendered " << file << "\n";
      }
    }
    emit(g, res, text.str());
  });
});

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Per hand: candidates per CPU-second, filtered grasps per CPU-hour (synthesis + simulation), and the crude
// approach seed's filtered grasps per CPU-hour as the baseline (seed variants: forward offsets).
std::vector<BenchResult> bench_synth(const Globals& g) {
  eval::pin_blas_threads();
  auto data = g.optional_data_dir();
  std::vector<std::pair<std::string, std::string>> cases;
  if (!data.empty())
    for (const auto& hand : hand_split().seen) cases.emplace_back(hand, "ycb+lemon");  // datasets/hand_split.yaml
  else cases = {{"parametric", "box"}}, std::fprintf(stderr, "bench synth: no data folder, parametric hand on a box only\n");
  std::vector<BenchResult> out;
  for (auto& [hand, object] : cases) {
    auto h = load_hand(data, hand);
    auto obj = load_synth_object(g, object);
    synth::SynthOptions opt;
    opt.jobs = 1;  // per-core rate
    synth::GraspSynthesizer syn(h.model, h.functional, *obj, opt);
    synth::SynthStats st;
    auto recs = syn.generate(12, 7, &st);
    auto f = run_filter(h.model, h.functional, obj, recs, g.jobs, "");
    // Baseline: the approach seed at a few forward offsets.
    eval::SimOptions so;
    so.filter_mode = true;
    eval::GraspSimulator sim(h.model, h.functional, std::make_shared<eval::GridShape>(obj), so);
    double c0 = cpu_now();
    std::vector<eval::GraspInput> seeds;
    for (double off : {-0.02, -0.01, 0.0, 0.01, 0.02}) {
      eval::SeedOptions seed_opt;
      seed_opt.forward_offset = off;
      seeds.push_back(eval::approach_grasp(sim, seed_opt));
    }
    double seed_cpu = cpu_now() - c0;
    auto base = eval::evaluate_grasps(sim, seeds, g.jobs, "");
    int base_ok = 0;
    for (auto& r : base) seed_cpu += r.cpu_seconds, base_ok += r.success;
    double rate = st.cpu_seconds > 0 ? double(recs.size()) / st.cpu_seconds : 0;
    double per_hour = 3600.0 * f.survivors / std::max(1e-9, st.cpu_seconds + f.cpu);
    double base_hour = 3600.0 * base_ok / std::max(1e-9, seed_cpu);
    out.push_back({hand + "/" + object + " candidates per CPU-s", rate, "1/s", std::nullopt, std::nullopt});
    out.push_back({hand + "/" + object + " filter survival", double(f.survivors) / std::max<size_t>(1, recs.size()), "fraction",
                   double(base_ok) / double(base.size()), std::nullopt});
    out.push_back({hand + "/" + object + " filtered grasps per CPU-hour", per_hour, "1/h", base_hour,
                   base_hour > 0 ? std::optional<double>(per_hour / base_hour) : std::nullopt});
  }
  return out;
}

BenchRegistrar breg("synth", bench_synth);

}  // namespace
}  // namespace funco::cli
