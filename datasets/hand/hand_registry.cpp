#include "datasets/hand/hand_registry.hpp"

#include <algorithm>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "datasets/hand/procedural.hpp"
#include "datasets/hand/urdf_loader.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco {

fs::path annotations_dir() {
  if (const char* env = std::getenv("FUNCO_ANNOTATIONS"); env && *env) return env;
  return fs::path(FUNCO_SOURCE_DIR) / "datasets" / "annotations";
}

std::vector<std::string> registered_hands() {
  static const std::vector<std::string> order = {"allegro", "barrett", "shadowhand", "leaphand", "xhand",
                                                 "robotiq_3finger", "dclaw", "ezgripper", "revo2"};
  std::vector<std::string> found;
  std::error_code ec;
  for (auto& e : fs::directory_iterator(annotations_dir(), ec))
    if (e.path().extension() == ".yaml") found.push_back(e.path().stem().string());
  std::sort(found.begin(), found.end(), [&](const std::string& a, const std::string& b) {
    auto ia = std::find(order.begin(), order.end(), a) - order.begin();
    auto ib = std::find(order.begin(), order.end(), b) - order.begin();
    return ia != ib ? ia < ib : a < b;
  });
  return found;
}

fs::path annotation_path(const std::string& name) {
  if (name.size() > 5 && name.substr(name.size() - 5) == ".yaml") return name;
  fs::path p = annotations_dir() / (name + ".yaml");
  if (!fs::exists(p)) {
    std::string known;
    for (auto& h : registered_hands()) known += " " + h;
    throw InputError("hand '" + name + "': no annotation " + p.string() + " (known:" + known + " parametric)");
  }
  return p;
}

fs::path resolve_urdf(const fs::path& data_dir, const std::string& field, const std::string& where) {
  fs::path meta_file = data_dir / "data_urdf/robot/urdf_assets_meta.json";
  if (fs::exists(meta_file)) {
    auto meta = nlohmann::json::parse(read_file(meta_file), nullptr, false);
    if (meta.is_discarded()) fail_input(meta_file.string(), "not valid JSON");
    if (meta.contains("urdf_path") && meta["urdf_path"].contains(field)) {
      std::string rel = meta["urdf_path"][field].get<std::string>();
      if (rel.rfind("data/", 0) == 0) rel = rel.substr(5);  // D(R,O) paths start with data/
      return data_dir / rel;
    }
  }
  fs::path p = data_dir / field;
  if (!fs::exists(p)) fail_input(where, "urdf: '" + field + "' is neither a key of " + meta_file.string() +
                                            " nor a file under the data folder");
  return p;
}

fs::path hand_urdf_path(const fs::path& data_dir, const std::string& name) {
  fs::path ann = annotation_path(name);
  return resolve_urdf(data_dir, load_annotation(ann).urdf, ann.string());
}

LoadedHand load_hand(const fs::path& data_dir, const std::string& name, const FunctionalOptions& opt) {
  LoadedHand h;
  if (name == "parametric") {
    h.model = parametric_hand();
    h.annotation = parametric_hand_annotation_parsed();
  } else {
    fs::path ann = annotation_path(name);
    h.annotation = load_annotation(ann);
    if (data_dir.empty()) throw InputError("hand '" + name + "' needs the data folder: pass --data DIR or set FUNCO_DATA");
    fs::path urdf = resolve_urdf(data_dir, h.annotation.urdf, ann.string());
    h.model = load_hand_urdf(urdf, h.annotation.hand);
    h.inputs = {ann, urdf};
  }
  h.functional = build_functional(h.model, h.annotation, opt);
  return h;
}

}  // namespace funco
