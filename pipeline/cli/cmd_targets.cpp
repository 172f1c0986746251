// `funco targets --grasps FILE`: per-grasp part poses for training (cached per grasp file and hand).
#include <map>
#include <sstream>

#include "datasets/object/object_cache.hpp"
#include "pipeline/cli/command.hpp"
#include "stages/targets.hpp"

namespace funco::cli {
namespace {

Registrar targets_cmd("targets", "grasp file -> cached part-pose targets per hand (DESIGN §6)", [](CLI::App& sub, Globals& g) {
  static std::string file;
  static bool force = false;
  sub.add_option("--grasps", file, "grasp file (.csv, .jsonl, .fgs, D(R,O) .pt)")->required();
  sub.add_flag("--force", force, "rebuild even when the cache is fresh");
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
    emit(g, out, text.str());
  });
});

}  // namespace
}  // namespace funco::cli
