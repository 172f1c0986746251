// `funco grasps`: the training grasp set (docs/design.md §8).
//   --build: synthesise + filter per hand x object (resumable stage), --out writes the assembled set (.fgs with a
//            manifest: generator version, seeds, per-pair candidate and survivor counts);
//   --filter FILE --out F: filter any grasp file (e.g. a D(R,O) cmap_dataset.pt) with the simulator;
//            --robust-wrist M keeps only grasps that also hold with the wrist moved M metres (resumable);
//   --stats [--file F]: per hand, split and object counts and diversity (default: the committed set).
// Under mpirun (docs/scaling.md) --build splits the pairs and --filter each pair's grasps over the ranks; rank 0
// writes --out. The other modes run in one process.
#include <charconv>
#include <cstdio>
#include <sstream>

#include "datasets/grasps/text_io.hpp"
#include "pipeline/cli/command.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/dist/distributed.hpp"
#include "stages/grasps.hpp"
#include "stages/grasp_files.hpp"

namespace funco::cli {
namespace {

std::string stats_text(const nlohmann::json& s) {
  std::ostringstream t;
  t << s["total"] << " grasps\n";
  for (auto& [hand, h] : s["hands"].items()) {
    t << "  " << hand << ": " << h["grasps"] << " grasps on " << h["objects"] << " objects (min " << h["min_per_object"]
      << " per object), splits " << h["per_split"].dump() << ", diversity " << h["diversity"].dump() << "\n";
  }
  return t.str();
}

Registrar grasps_cmd("grasps", "training grasp set: synthesise + filter (--build), --filter a file, --stats", [](CLI::App& sub, Globals& g) {
  static GraspsStageOptions opt;
  static bool build = false, stats = false, no_resume = false;
  static int candidates = 0;
  static std::string file, filter_file, out, method;
  static std::vector<std::string> hand_targets, merge;
  static RobustMargin margin;
  sub.add_flag("--build", build, "synthesise and filter grasps per hand x object (resumes where it stopped)");
  sub.add_flag("--stats", stats, "counts per hand, split and object, and diversity");
  sub.add_option("--candidates", candidates, "write N unfiltered candidates per hand x object to --out (the synthesiser baseline)")->check(CLI::Range(0, 100000));
  sub.add_option("--method", method, "with --candidates: the records' method label (default: synth), e.g. synth-heldout");
  sub.add_option("--merge", merge, "concatenate these grasp files into --out (e.g. a training set and held-out grasps)")->delimiter(',');
  sub.add_option("--file", file, "grasp file for --stats (default: the committed set)");
  sub.add_option("--filter", filter_file, "grasp file to filter with the simulator (.csv/.jsonl/.fgs/.pt)");
  sub.add_option("--robust-wrist", margin.wrist_m, "with --filter: keep a grasp only if it also holds with the wrist moved M metres (0: off)")
      ->check(CLI::Range(0.0, 1.0));
  sub.add_option("--robust-trials", margin.trials, "with --robust-wrist: random directions a grasp must hold in")
      ->check(CLI::Range(1, 1000));
  sub.add_option("--out", out, "output grasp file (.fgs/.csv/.jsonl)");
  sub.add_option("--hands", opt.hands, "hands (default: the seen hands of datasets/hand_split.yaml; with --filter: only these hands' records)")->delimiter(',');
  sub.add_option("--objects", opt.objects, "objects (default: every present object of --split; with --filter: only these)")->delimiter(',');
  sub.add_option("--split", opt.split, "object split for the default objects")->check(CLI::IsMember({"train", "validate"}));
  sub.add_option("--target", opt.target, "filtered grasps per hand x object")->check(CLI::Range(0, 100000));
  sub.add_option("--hand-target", hand_targets, "per-hand target, HAND=N with N in [0, 100000] (repeatable)");
  sub.add_option("--round", opt.round, "candidates per round (the unit of resumption)")->check(CLI::Range(1, 10000));
  sub.add_option("--max-candidates", opt.max_candidates, "candidates per hand x object at most")->check(CLI::Range(1, 1000000));
  sub.add_option("--seed", opt.seed, "generation seed")->check(CLI::NonNegativeNumber);
  sub.add_option("--resume-from", opt.resume_from, "with --build: a set this stage wrote; pairs missing from the cache start from it (default: --out when it is .fgs)");
  sub.add_flag("--no-resume", no_resume, "with --build: do not start pairs from --out");
  sub.add_flag("--cached", opt.cached_only, "with --build: assemble what the cache holds, synthesise nothing");
  sub.callback([&g] {
    if (int(build) + int(stats) + int(!filter_file.empty()) + int(candidates > 0) + int(!merge.empty()) != 1)
      throw InputError("grasps: give exactly one of --build, --candidates N, --filter FILE, --merge FILES, --stats");
    for (const auto& ht : hand_targets) {
      auto eq = ht.find('=');
      if (eq == std::string::npos) throw InputError("--hand-target '" + ht + "': expected HAND=N");
      // The whole of N, within --target's range (std::stoi took "5x" as 5 and 2e9 as a target).
      int n = -1;
      const char *first = ht.data() + eq + 1, *last = ht.data() + ht.size();
      auto [end, ec] = std::from_chars(first, last, n);
      if (ec != std::errc() || end != last || first == last) throw InputError("--hand-target '" + ht + "': N is not a whole number");
      if (n < 0 || n > 100000) throw InputError("--hand-target '" + ht + "': N is outside [0, 100000] (as --target)");
      opt.hand_target[ht.substr(0, eq)] = n;
    }
    if (opt.hands.size() == 1 && opt.hands[0] == "all") opt.hands = registered_hands();
    if (margin.wrist_m > 0 && filter_file.empty()) throw InputError("grasps: --robust-wrist needs --filter FILE");
    if (dist::size() > 1 && !build && filter_file.empty())
      throw InputError("grasps: runs in one process but with --build or --filter; under mpirun give one of them");
    opt.jobs = dist::threads_per_rank(g.jobs);  // under mpirun: the machine's cores shared by its ranks
    if (stats) {
      std::filesystem::path f = file.empty() ? default_grasp_set() : std::filesystem::path(file);
      auto records = read_hand_grasps(f, g.optional_data_dir());
      auto s = grasp_set_stats(g.optional_data_dir(), records);
      s["file"] = f.string();
      emit(g, s, f.string() + ": " + stats_text(s));
      return;
    }
    if (candidates > 0) {
      if (out.empty()) throw InputError("grasps --candidates: --out FILE is required");
      auto records = synthesize_candidates(g.cache_dir(), g.data_dir(), opt, candidates);
      if (!method.empty())
        for (auto& r : records) r.method = method;
      write_hand_grasps(out, records, g.optional_data_dir());
      nlohmann::json j = grasp_set_stats(g.optional_data_dir(), records);
      j["out"] = out;
      emit(g, j, stats_text(j) + "-> " + out + "\n");
      return;
    }
    if (!merge.empty()) {
      if (out.empty()) throw InputError("grasps --merge: --out FILE is required");
      std::vector<grasps::GraspRecord> all;
      for (const auto& f : merge) {
        auto r = read_hand_grasps(f, g.optional_data_dir());
        all.insert(all.end(), r.begin(), r.end());
      }
      if (std::filesystem::path(out).extension() == ".fgs") {
        grasps::GraspSetManifest m;
        m.generator = "funco grasps --merge", m.generator_version = "1", m.extra = {{"inputs", merge}};
        grasps::write_grasp_set(out, all, m);
      } else {
        write_hand_grasps(out, all, g.optional_data_dir());
      }
      nlohmann::json j = grasp_set_stats(g.optional_data_dir(), all);
      j["out"] = out;
      emit(g, j, stats_text(j) + "-> " + out + "\n");
      return;
    }
    if (!filter_file.empty()) {
      if (out.empty()) throw InputError("grasps --filter: --out FILE is required");
      auto j = filter_grasp_file(g.cache_dir(), g.optional_data_dir(), filter_file, opt.hands, opt.objects, margin, out, opt.jobs);
      if (!dist::is_root()) return;  // rank 0 wrote --out and reports
      emit(g, j, j["survivors"].dump() + " of " + j["grasps"].dump() + " grasps survive the filter -> " + out + "\n");
      return;
    }
    // Continue from the set being rebuilt (e.g. the committed one in a fresh clone) unless told otherwise.
    if (opt.resume_from.empty() && !no_resume && std::filesystem::path(out).extension() == ".fgs") opt.resume_from = out;
    auto res = run_grasps_stage(g.cache_dir(), opt.objects.empty() ? g.data_dir() : g.optional_data_dir(), opt);
    if (!dist::is_root()) return;  // rank 0 gathered every pair: it alone writes --out and reports
    double synth_cpu = 0, filter_cpu = 0;
    int candidates = 0;
    for (auto& p : res.pairs) synth_cpu += p.synth_cpu, filter_cpu += p.filter_cpu, candidates += p.candidates;
    nlohmann::json j = grasp_set_stats(g.optional_data_dir(), res.survivors);
    j["candidates"] = candidates;
    j["synth_cpu_s"] = synth_cpu;
    j["filter_cpu_s"] = filter_cpu;
    if (!out.empty()) {
      write_stage_grasp_set(out, res, opt, g.optional_data_dir());
      j["out"] = out;
    }
    int resumed = 0;
    for (auto& p : res.pairs) resumed += p.resumed;
    j["resumed_pairs"] = resumed;
    j["pairs"] = pairs_json(res);
    char line[160];
    std::snprintf(line, sizeof line, "%d candidates, synthesis %.0f CPU-s, filter %.0f CPU-s\n", candidates, synth_cpu, filter_cpu);
    emit(g, j, stats_text(j) + line);
  });
});

}  // namespace
}  // namespace funco::cli
