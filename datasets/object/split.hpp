#pragma once
// The object split of the data folder (D(R,O) layout): CMapDataset_filtered/split_train_validate_objects.json
// lists "dataset+name" per split; meshes live at data_urdf/object/<dataset>/<name>/<name>.stl.
#include <filesystem>
#include <string>
#include <vector>

namespace funco::object {

struct ObjectEntry {
  std::string name;     // "contactdb+alarm_clock": the id used everywhere (cache items, CLI, reports)
  std::string dataset;  // "contactdb"
  std::string short_name;  // "alarm_clock"
  std::string split;    // "train" or "validate"
  std::filesystem::path mesh_path;
  bool present = false;  // mesh file exists
};

std::filesystem::path split_file(const std::filesystem::path& data_dir);
std::filesystem::path mesh_path(const std::filesystem::path& data_dir, const std::string& name);

// Every object of the split, train first, in file order. InputError naming the split file when it is
// missing or malformed (not an object of string arrays, a name without '+', a duplicate name).
std::vector<ObjectEntry> read_split(const std::filesystem::path& data_dir);

// One entry by name (also accepts names not in the split when their mesh exists: split = "").
ObjectEntry find_object(const std::filesystem::path& data_dir, const std::string& name);

}  // namespace funco::object
