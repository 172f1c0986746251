#pragma once
// The `objects` stage logic (used by stages/objects.hpp and `funco objects`; it lives in funco_object so
// tests/object can exercise it): for every object of the split, build the ObjectModel (repair, mass properties,
// surface samples, SDF) and cache it per object with StageCache. Key = mesh file hash + build options +
// stage version, so a rerun rebuilds only changed meshes; a corrupt or truncated cache file is detected
// (manifest hash / blob checksum) and rebuilt. Missing meshes are reported by name and skipped.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/object/split.hpp"
#include "models/object/object_model.hpp"

namespace funco::object {

// 2: hole filling independent of the heap (contactdb+toothpaste had one of two caps; caches of version 1 are rebuilt).
inline constexpr int kObjectsStageVersion = 2;

struct ObjectsOptions {
  ObjectBuildOptions build;
  int jobs = 0;        // objects built in parallel (0 = all cores)
  bool force = false;  // rebuild even when fresh
};

struct ObjectResult {
  ObjectEntry entry;
  std::string status;   // "ok", "repaired", "missing", "error"
  bool rebuilt = false;  // false when the cache was fresh
  std::string error;
  bool internal_error = false;  // the error was not bad input (a failed write, a full disk): exit 1, not 2
  nlohmann::json summary;  // ObjectModel::summary() when built/loaded
  nlohmann::json to_json() const;
};

// Cache key of one object's mesh under the options.
nlohmann::json object_cache_key(const std::filesystem::path& mesh_path, const ObjectBuildOptions& opt);
nlohmann::json object_cache_key(uint64_t mesh_hash, const ObjectBuildOptions& opt);  // of the mesh file's bytes

// Builds (or validates the cache of) every entry, in parallel over objects, with a progress bar.
// Never throws for one bad object: its result has status "error" and the message.
std::vector<ObjectResult> run_objects_stage(const std::filesystem::path& cache_root, const std::vector<ObjectEntry>& entries,
                                            const ObjectsOptions& opt = {});

// The loader other stages call: the cached model, built into the cache first if needed.
// InputError when the object is unknown / its mesh missing or unusable.
ObjectModel load_object(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                const std::string& name, const ObjectBuildOptions& opt = {});
ObjectModel load_object(const std::filesystem::path& cache_root, const ObjectEntry& entry,
                                const ObjectBuildOptions& opt = {}, bool* rebuilt = nullptr);

}  // namespace funco::object
