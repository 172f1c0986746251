// `funco export --grasps FILE --out DIR [--rows 1,3-5] [--states]`: one binary glTF per grasp (models/hand/grasp_gltf.hpp).
#include <map>
#include <sstream>

#include "datasets/hand/hand_registry.hpp"
#include "eval/viewer.hpp"
#include "models/hand/grasp_gltf.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/io.hpp"
#include "stages/grasp_files.hpp"
#include "stages/simulate.hpp"

namespace funco::cli {
namespace {

// "1,3-5" -> {0, 2, 3, 4} (rows count from 1, as in the output file names); empty: every row.
std::vector<size_t> parse_rows(const std::string& spec, size_t count) {
  std::vector<size_t> rows;
  if (spec.empty()) {
    for (size_t i = 0; i < count; ++i) rows.push_back(i);
    return rows;
  }
  std::stringstream ss(spec);
  for (std::string item; std::getline(ss, item, ',');) {
    const size_t dash = item.find('-');
    size_t a = 0, b = 0;
    try {
      a = std::stoul(item.substr(0, dash));
      b = dash == std::string::npos ? a : std::stoul(item.substr(dash + 1));
    } catch (const std::exception&) {
      throw InputError("--rows '" + spec + "': '" + item + "' is not N or N-M");
    }
    if (a < 1 || b < a || b > count)
      throw InputError("--rows '" + spec + "': '" + item + "' is outside 1.." + std::to_string(count));
    for (size_t r = a; r <= b; ++r) rows.push_back(r - 1);
  }
  return rows;
}

Registrar export_cmd("export", "write grasps as binary glTF (.glb): hand, object, penetrating points; --states adds the simulator's start and set-point",
                     [](CLI::App& sub, Globals& g) {
  static std::string grasps_file, out, rows_spec, format = "glb";
  static bool states = false;
  sub.add_option("--grasps", grasps_file, "grasp file (.csv, .jsonl, .fgs, .pt)")->required();
  sub.add_option("--out", out, "output folder (one <row>_<hand>_<object>.glb per grasp)")->required();
  sub.add_option("--rows", rows_spec, "rows to export, counted from 1: 1,3-5 (default: all)");
  sub.add_option("--format", format, "glb (binary glTF 2.0)")->check(CLI::IsMember({"glb"}));
  sub.add_flag("--states", states, "also the simulator's outer (start) and inner (set-point) joint states, as scenes 2 and 3");
  sub.callback([&g] {
    const auto data = g.optional_data_dir();
    const auto records = read_hand_grasps(grasps_file, data);
    const auto rows = parse_rows(rows_spec, records.size());
    std::map<std::string, LoadedHand> hands;
    nlohmann::json files = nlohmann::json::array();
    for (size_t i : rows) {
      const auto& r = records[i];
      if (!hands.count(r.hand)) hands.emplace(r.hand, load_hand(data, r.hand));
      const LoadedHand& h = hands.at(r.hand);
      if (r.q.size() != h.model.dof())
        fail_input(grasps_file, "row " + std::to_string(i + 1) + ": hand '" + r.hand + "' has " + std::to_string(h.model.dof()) +
                                    " joints, the record gives " + std::to_string(r.q.size()));
      auto shape = eval::object_shape(g.cache_dir(), data, r.object);
      const auto scenes = eval::grasp_scenes(h.model, h.functional, r.q, states);
      nlohmann::json extras = {{"hand", r.hand}, {"object", r.object}, {"method", r.method}, {"row", i + 1}};
      const std::string bytes = grasp_glb(h.model, h.functional, Pose::from(r.T_w), scenes, shape->mesh(),
                                          [&](const Eigen::Vector3d& p) { return shape->sdf(p); }, extras.dump());
      const std::string file = (std::filesystem::path(out) / strprintf("%04zu_%s_%s.glb", i + 1, r.hand.c_str(), r.object.c_str())).string();
      write_file_atomic(file, bytes);
      files.push_back(file);
    }
    emit(g, {{"files", files}, {"grasps", rows.size()}},
         strprintf("%zu grasps -> %s (binary glTF 2.0)\n", rows.size(), out.c_str()));
  });
});

}  // namespace
}  // namespace funco::cli
