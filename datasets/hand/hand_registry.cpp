#include "datasets/hand/hand_registry.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "datasets/hand/procedural.hpp"
#include "datasets/hand/urdf_loader.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco {

namespace {

std::vector<fs::path>& cli_annotation_dirs() {
  static std::vector<fs::path> dirs;
  return dirs;
}

std::vector<std::string> read_hand_list(const YAML::Node& root, const char* field, const fs::path& file) {
  const YAML::Node n = root[field];
  if (!n || !n.IsSequence()) fail_input(file.string(), std::string("'") + field + "' must be a list of hand names");
  std::vector<std::string> out;
  for (const auto& e : n) {
    if (!e.IsScalar() || e.Scalar().empty()) fail_input(file.string(), std::string("'") + field + "' holds a non-name");
    out.push_back(e.Scalar());
  }
  return out;
}

}  // namespace

void add_annotation_dir(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw InputError("--annotations " + dir.string() + ": not a folder");
  cli_annotation_dirs().push_back(dir);
}

std::vector<fs::path> annotation_dirs() {
  std::vector<fs::path> dirs = cli_annotation_dirs();
  if (const char* env = std::getenv("FUNCO_ANNOTATIONS"); env && *env) {
    std::string list = env;
    for (size_t start = 0; start <= list.size();) {
      size_t end = std::min(list.find(':', start), list.size());
      if (end > start) dirs.emplace_back(list.substr(start, end - start));
      start = end + 1;
    }
  }
  dirs.push_back(fs::path(FUNCO_SOURCE_DIR) / "datasets" / "annotations");
  return dirs;
}

const HandSplit& hand_split() {
  static const HandSplit split = [] {
    const fs::path file = fs::path(FUNCO_SOURCE_DIR) / "datasets" / "hand_split.yaml";
    YAML::Node root;
    try {
      root = YAML::LoadFile(file.string());
    } catch (const YAML::Exception& e) {
      fail_input(file.string(), std::string("not readable YAML: ") + e.what());
    }
    HandSplit s;
    s.seen = read_hand_list(root, "seen", file);
    s.unseen = read_hand_list(root, "unseen", file);
    for (const auto& h : s.seen)
      if (std::find(s.unseen.begin(), s.unseen.end(), h) != s.unseen.end())
        fail_input(file.string(), "hand '" + h + "' is both seen and unseen");
    return s;
  }();
  return split;
}

bool is_seen_hand(const std::string& hand) {
  const auto& seen = hand_split().seen;
  return std::find(seen.begin(), seen.end(), parse_hand_name(hand).base) != seen.end();
}

std::vector<std::string> registered_hands() {
  std::vector<std::string> order = hand_split().seen;
  order.insert(order.end(), hand_split().unseen.begin(), hand_split().unseen.end());
  std::vector<std::string> found;
  for (const auto& dir : annotation_dirs()) {
    std::error_code ec;
    for (auto& e : fs::directory_iterator(dir, ec)) {
      const std::string name = e.path().stem().string();
      if (e.path().extension() == ".yaml" && std::find(found.begin(), found.end(), name) == found.end())
        found.push_back(name);
    }
  }
  std::sort(found.begin(), found.end(), [&](const std::string& a, const std::string& b) {
    auto ia = std::find(order.begin(), order.end(), a) - order.begin();
    auto ib = std::find(order.begin(), order.end(), b) - order.begin();
    return ia != ib ? ia < ib : a < b;
  });
  return found;
}

static constexpr const char* kFingerScaleTag = "@fingers";

HandName parse_hand_name(const std::string& name) {
  const size_t at = name.rfind(kFingerScaleTag);
  if (at == std::string::npos) return {name, 1.0};
  const std::string text = name.substr(at + std::strlen(kFingerScaleTag));
  char* end = nullptr;
  const double s = std::strtod(text.c_str(), &end);
  static_assert(kMinFingerScale == 0.5 && kMaxFingerScale == 2.0, "the message below names the range");
  if (at == 0 || text.empty() || *end != '\0' || !(s >= kMinFingerScale && s <= kMaxFingerScale))
    throw InputError("hand '" + name + "': a finger-scaled hand is <hand>" + kFingerScaleTag + "<S> with S in [0.5, 2], " +
                     "e.g. leaphand" + kFingerScaleTag + "1.20");
  return {name.substr(0, at), s};
}

std::string finger_scaled_name(const std::string& hand, double scale) {
  if (scale == 1.0) return hand;
  char text[32];
  std::snprintf(text, sizeof text, "%.2f", scale);
  const std::string name = hand + kFingerScaleTag + text;
  parse_hand_name(name);  // the range check
  return name;
}

fs::path annotation_path(const std::string& full_name) {
  if (full_name.size() > 5 && full_name.substr(full_name.size() - 5) == ".yaml") return full_name;
  const std::string name = parse_hand_name(full_name).base;
  std::string searched;
  for (const auto& dir : annotation_dirs()) {
    fs::path p = dir / (name + ".yaml");
    if (fs::exists(p)) return p;
    searched += (searched.empty() ? "" : ", ") + dir.string();
  }
  std::string known;
  for (auto& h : registered_hands()) known += " " + h;
  throw InputError("hand '" + name + "': no annotation " + name + ".yaml in " + searched + " (known:" + known +
                   " parametric; a hand annotated elsewhere: --annotations DIR or FUNCO_ANNOTATIONS=DIR[:DIR])");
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

LoadedHand load_hand(const fs::path& data_dir, const std::string& full_name, const FunctionalOptions& opt) {
  const HandName hn = parse_hand_name(full_name);
  const std::string& name = hn.base;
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
  if (hn.finger_scale != 1.0) {
    // The stretch follows the canonical forward axes, whatever representation `opt` asks for afterwards.
    h.model = scale_fingers(h.model, build_functional(h.model, h.annotation), hn.finger_scale);
    h.model.name = full_name;
  }
  h.functional = build_functional(h.model, h.annotation, opt);
  if (hn.finger_scale != 1.0) h.functional.hand = full_name;  // what the hand's records and tensors are named
  return h;
}

}  // namespace funco
