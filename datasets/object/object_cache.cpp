#include "datasets/object/object_cache.hpp"

#include <mutex>

#include "pipeline/core/cache.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/parallel.hpp"
#include "pipeline/core/progress.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace funco::object {

static constexpr const char* kBlobKind = "funco.object";
static constexpr uint32_t kBlobVersion = 2;  // 2: no build time (the bytes depend on the mesh and options alone)

json ObjectResult::to_json() const {
  json j = {{"name", entry.name}, {"split", entry.split}, {"status", status}, {"rebuilt", rebuilt}};
  if (!error.empty()) j["error"] = error;
  if (status == "missing") j["mesh"] = entry.mesh_path.string();
  for (const char* k : {"triangles", "volume", "mass", "scale", "sdf_resolution", "max_sdf_error", "mass_method", "voxel", "build_seconds"})
    if (summary.contains(k)) j[k] = summary[k];
  if (summary.contains("sdf_check")) j["sdf_sign_errors"] = summary["sdf_check"]["sign_errors"];
  if (summary.contains("repair")) {
    j["repairs"] = summary["repair"]["actions"];
    j["inside_method"] = summary["repair"]["inside_method"];
    j["closed_before_repair"] = summary["repair"]["closed_before"];
  }
  return j;
}

json object_cache_key(uint64_t mesh_hash, const ObjectBuildOptions& o) {
  return {{"mesh_hash", hex64(mesh_hash)}, {"resolution", o.sdf.resolution}, {"padding", o.sdf.padding},
          {"samples", o.samples}, {"density", o.density}, {"check_points", o.check_points}, {"seed", o.seed}};
}

json object_cache_key(const fs::path& mesh_path, const ObjectBuildOptions& o) {
  return object_cache_key(hash_file(mesh_path), o);
}

ObjectModel load_object(const fs::path& cache_root, const ObjectEntry& e, const ObjectBuildOptions& opt,
                                bool* rebuilt) {
  if (!e.present) fail_input(e.mesh_path.string(), "mesh of object '" + e.name + "' is missing");
  StageCache cache(cache_root, "objects", kObjectsStageVersion);
  // Read once: the model is built from the very bytes the key hashes (a mesh replaced meanwhile cannot be cached
  // under the other's hash).
  std::error_code size_ec;  // an absurd file is refused before it is read (a missing one is read_file's to report)
  if (const auto bytes = fs::file_size(e.mesh_path, size_ec); !size_ec && bytes > kMaxObjectFileBytes)
    fail_input(e.mesh_path.string(), strprintf("%ju bytes, more than an object mesh may have (%ju)", bytes, kMaxObjectFileBytes));
  const std::string mesh_bytes = read_file(e.mesh_path);
  const json key = object_cache_key(hash64(mesh_bytes), opt);
  const fs::path blob = cache.path(e.name, ".bin");
  if (rebuilt) *rebuilt = false;
  if (cache.fresh(e.name, key)) {
    try {
      return ObjectModel::deserialize(load_blob(blob, kBlobKind, kBlobVersion), blob.string());
    } catch (const CorruptCache&) {
      // fall through: rebuild
    }
  }
  ObjectBuildOptions o = opt;
  o.sdf.jobs = 1;
  TriMesh mesh = load_mesh(mesh_bytes, e.mesh_path);
  check_object_mesh(mesh, e.mesh_path.string());  // before the repair and the SDF
  ObjectModel m = build_object_model(e.name, mesh, o);
  fs::create_directories(cache.dir());
  save_blob(blob, kBlobKind, kBlobVersion, m.serialize());
  cache.commit(e.name, key, {blob});
  if (rebuilt) *rebuilt = true;
  return m;
}

ObjectModel load_object(const fs::path& cache_root, const fs::path& data_dir, const std::string& name,
                                const ObjectBuildOptions& opt) {
  return load_object(cache_root, find_object(data_dir, name), opt);
}

std::vector<ObjectResult> run_objects_stage(const fs::path& cache_root, const std::vector<ObjectEntry>& entries,
                                            const ObjectsOptions& opt) {
  std::vector<ObjectResult> results(entries.size());
  if (opt.force) {
    StageCache cache(cache_root, "objects", kObjectsStageVersion);
    std::error_code ec;
    for (const auto& e : entries) fs::remove(cache.manifest_path(e.name), ec);
  }
  Progress progress("objects", entries.size());
  parallel_for(entries.size(), opt.jobs, [&](size_t i) {
    ObjectResult& r = results[i];
    r.entry = entries[i];
    if (!r.entry.present) {
      r.status = "missing";
    } else {
      try {
        ObjectModel m = load_object(cache_root, r.entry, opt.build, &r.rebuilt);
        r.summary = m.summary();
        r.status = m.repair.repaired() ? "repaired" : "ok";
      } catch (const InputError& ex) {
        r.status = "error";
        r.error = ex.what();
      } catch (const std::exception& ex) {
        r.status = "error";
        r.error = ex.what();
        r.internal_error = true;
      }
    }
    progress.tick();
  });
  progress.finish();
  return results;
}

}  // namespace funco::object
