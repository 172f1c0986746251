// `funco targets --grasps FILE`: per-grasp part poses for training (cached per grasp file and hand).
#include <cstdio>
#include <map>
#include <sstream>

#include "datasets/grasps/text_io.hpp"
#include "datasets/object/object_cache.hpp"
#include "models/funco/realiser.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/format.hpp"
#include "stages/targets.hpp"
#include "stages/grasp_files.hpp"

namespace funco::cli {
namespace {

Registrar targets_cmd("targets", "grasp file -> cached part-pose targets per hand (docs/design.md §6)", [](CLI::App& sub, Globals& g) {
  static std::string file;
  static bool force = false;
  static std::string realise;
  static int per_hand = 0;
  static uint64_t seed = 1;
  sub.add_option("--grasps", file, "grasp file (.csv, .jsonl, .fgs, D(R,O) .pt)")->required();
  sub.add_flag("--force", force, "rebuild even when the cache is fresh");
  sub.add_option("--realise", realise,
                 "also write each target round-tripped through x0 and the generator's IK (method targets+ik) to this "
                 "grasp file: `funco eval` on it is the ceiling of a perfect denoiser");
  sub.add_option("--per-hand", per_hand, "with --realise: at most this many grasps per hand, evenly strided (0 = all)")->check(CLI::Range(0, 1000000));
  sub.add_option("--seed", seed, "with --realise: seed of the reference configuration drawn per grasp")->check(CLI::NonNegativeNumber);
  sub.callback([&g] {
    std::filesystem::path data = g.optional_data_dir();
    std::map<std::string, double> scales;
    auto scale = [&](const std::string& name) {
      auto it = scales.find(name);
      if (it == scales.end()) it = scales.emplace(name, object::load_object(g.cache_dir(), g.data_dir(), name).scale).first;
      return it->second;
    };
    auto sets = run_targets_stage(g.cache_dir(), data, file, scale, force);
    nlohmann::json out = {{"grasps", file}, {"hands", nlohmann::json::array()}};
    std::ostringstream text;
    for (auto& t : sets) {
      out["hands"].push_back(nlohmann::json{{"hand", t.hand}, {"grasps", int(t.targets.size())},
                                            {"objects", int(t.objects.size())}, {"rebuilt", t.rebuilt}});
      text << t.hand << ": " << t.targets.size() << " grasps on " << t.objects.size() << " objects ("
           << (t.rebuilt ? "built" : "cached") << ")\n";
    }
    if (!realise.empty()) {
      std::vector<grasps::GraspRecord> all;
      for (auto& t : sets) {
        std::vector<double> rms;
        for (auto& r : realise_targets(g.cache_dir(), g.data_dir(), t, per_hand, seed, &rms)) all.push_back(std::move(r));
        const IkFitSummary fit = summarise_ik_fit(rms);
        for (auto& h : out["hands"])
          if (h["hand"] == t.hand) h["realised"] = {{"grasps", rms.size()}, {"ik_rms_mean_m", fit.mean}, {"ik_rms_max_m", fit.max}};
        text << strprintf("%s: %zu realised, IK rms mean %.2f mm, max %.2f mm\n", t.hand.c_str(), rms.size(), fit.mean * 1e3,
                          fit.max * 1e3);
      }
      write_hand_grasps(realise, all, g.optional_data_dir());
      out["realised"] = realise;
      text << "-> " << realise << "\n";
    }
    emit(g, out, text.str());
  });
});

}  // namespace
}  // namespace funco::cli
