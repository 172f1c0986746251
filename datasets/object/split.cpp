#include "datasets/object/split.hpp"

#include <set>

#include <nlohmann/json.hpp>

#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace fs = std::filesystem;

namespace funco::object {

fs::path split_file(const fs::path& data_dir) { return data_dir / "CMapDataset_filtered" / "split_train_validate_objects.json"; }

static void split_name(const std::string& where, const std::string& name, std::string& dataset, std::string& short_name) {
  auto plus = name.find('+');
  if (plus == std::string::npos || plus == 0 || plus + 1 == name.size() || name.find('/') != std::string::npos ||
      name.find("..") != std::string::npos)
    fail_input(where, "object name '" + name + "' is not of the form dataset+name");
  dataset = name.substr(0, plus);
  short_name = name.substr(plus + 1);
}

fs::path mesh_path(const fs::path& data_dir, const std::string& name) {
  std::string dataset, short_name;
  split_name("object", name, dataset, short_name);
  return data_dir / "data_urdf" / "object" / dataset / short_name / (short_name + ".stl");
}

std::vector<ObjectEntry> read_split(const fs::path& data_dir) {
  const fs::path file = split_file(data_dir);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(file));
  } catch (const nlohmann::json::exception& e) {
    fail_input(file.string(), std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object()) fail_input(file.string(), "expected an object {\"train\": [...], \"validate\": [...]}");
  std::vector<ObjectEntry> out;
  std::set<std::string> seen;
  for (const char* split : {"train", "validate"}) {
    if (!j.contains(split)) fail_input(file.string(), std::string("missing key '") + split + "'");
    const auto& list = j[split];
    if (!list.is_array()) fail_input(file.string(), std::string("'") + split + "' is not an array");
    for (const auto& item : list) {
      if (!item.is_string()) fail_input(file.string(), std::string("'") + split + "' holds a non-string entry");
      ObjectEntry e;
      e.name = item.get<std::string>();
      e.split = split;
      split_name(file.string(), e.name, e.dataset, e.short_name);
      if (!seen.insert(e.name).second) fail_input(file.string(), "object '" + e.name + "' listed twice");
      e.mesh_path = mesh_path(data_dir, e.name);
      std::error_code ec;
      e.present = fs::is_regular_file(e.mesh_path, ec);
      out.push_back(std::move(e));
    }
  }
  return out;
}

ObjectEntry find_object(const fs::path& data_dir, const std::string& name) {
  for (auto& e : read_split(data_dir))
    if (e.name == name) return e;
  ObjectEntry e;
  e.name = name;
  split_name("--object", name, e.dataset, e.short_name);
  e.mesh_path = mesh_path(data_dir, name);
  std::error_code ec;
  e.present = fs::is_regular_file(e.mesh_path, ec);
  if (!e.present) fail_input(e.mesh_path.string(), "object '" + name + "' is not in the split and has no mesh");
  return e;
}

}  // namespace funco::object
