#include "eval/viewer.hpp"

#include <nlohmann/json.hpp>

#include "eval/simulator.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco::eval {

namespace fs = std::filesystem;

std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16 | uint32_t(uint8_t(bytes[i + 1])) << 8 | uint8_t(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += k[(v >> s) & 63];
  }
  if (i < bytes.size()) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::vector<GraspScene> grasp_scenes(const HandModel& m, const FunctionalHand& fh, const Eigen::VectorXd& q,
                                     bool with_states) {
  std::vector<GraspScene> scenes{{"grasp", q}};
  if (!with_states) return scenes;
  const SimOptions sim;
  Eigen::VectorXd outer, inner;
  closing_targets(m, fh, q, sim.open_fraction, sim.squeeze_fraction, outer, inner);
  scenes.push_back({"outer (simulation start)", outer});
  scenes.push_back({"inner (closing set-point)", inner});
  return scenes;
}

std::vector<fs::path> write_viewer(const fs::path& out, const std::vector<ViewerGrasp>& grasps) {
  if (grasps.empty()) throw InputError(out.string() + ": no grasps for the 3D viewer");
  const fs::path src = fs::path(FUNCO_SOURCE_DIR) / "eval" / "viewer";
  std::vector<fs::path> files;
  auto copy = [&](const fs::path& from, const fs::path& to) {
    write_file_atomic(to, read_file(from));
    files.push_back(to);
  };
  copy(src / "viewer.html", out / "viewer.html");
  for (const char* f : {"three.min.js", "GLTFLoader.js", "OrbitControls.js", "LICENSE"})
    copy(src / "three-0.147.0" / f, out / "viewer" / (std::string(f) == "LICENSE" ? "LICENSE.three.txt" : f));
  nlohmann::json list = nlohmann::json::array();
  for (const auto& g : grasps) list.push_back({{"title", g.title}, {"info", g.info}, {"glb", base64(g.glb)}});
  write_file_atomic(out / "viewer" / "grasps.js", "window.FUNCO_GRASPS = " + list.dump() + ";\n");
  files.push_back(out / "viewer" / "grasps.js");
  return files;
}

}  // namespace funco::eval
