#pragma once
// Everything the toolkit knows about one object, built from its mesh: repaired mesh, repair report,
// mass properties, surface samples + normals, scale, SDF grid and the SDF accuracy check. Serialisable
// into one checksummed cache blob (see stages/objects.hpp for the cached loader).
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "models/object/mass.hpp"
#include "models/mesh/mesh.hpp"
#include "models/object/repair.hpp"
#include "models/object/sampling.hpp"
#include "models/object/sdf.hpp"

namespace funco::object {

// The sizes an object mesh may have (the data's largest: 82 176 triangles, 0.2 m from its origin, a 4 MB file):
// the repair, samples and SDF cost grows with the triangles, and the SDF box with the extent. Beyond them the mesh
// is refused, naming its file, before any of that work.
inline constexpr size_t kMaxObjectTriangles = 2'000'000;
inline constexpr double kMaxObjectRadius = 2.0;                  // m: every vertex within this of the frame's origin
inline constexpr uintmax_t kMaxObjectFileBytes = uintmax_t(1) << 30;  // checked before the file is read
// InputError naming `where` for a mesh beyond kMaxObjectTriangles or kMaxObjectRadius, or with a non-finite vertex.
void check_object_mesh(const TriMesh& m, const std::string& where);

struct ObjectBuildOptions {
  SdfOptions sdf;
  size_t samples = kDefaultSurfaceSamples;
  double density = kDefaultDensity;
  size_t check_points = 4000;  // SDF accuracy check: half uniform in the grid box, half near the surface
  uint64_t seed = 0x5eed;
};

struct SdfCheck {
  size_t points = 0;
  double max_abs_error = 0;    // |grid - exact| over the check points (m)
  double half_diagonal = 0;    // the bound the error must stay within (m)
  size_t sign_errors = 0;      // wrong sign at points farther than one voxel diagonal from the surface
  nlohmann::json to_json() const;
};

struct ObjectModel {
  std::string name;
  TriMesh mesh;           // repaired surface, object frame (m)
  RepairReport repair;
  MassProperties mass;
  std::string mass_method;  // "divergence" (exact, closed surface) or "sdf_grid" (overlapping/open surfaces)
  SurfaceSamples samples;
  double scale = 0;         // object_scale(samples): bounding radius about the origin
  SdfGrid sdf;
  SdfCheck check;
  double build_seconds = 0;  // of build_object_model; not in the cache file, which holds the same bytes every build

  // Short summary for reports and the CLI.
  nlohmann::json summary() const;
  std::string serialize() const;
  static ObjectModel deserialize(std::string_view bytes, const std::string& where);  // CorruptCache
};

// Repair, mass properties, samples, SDF, check. Throws InputError for an unusable mesh (no area).
ObjectModel build_object_model(const std::string& name, const TriMesh& raw, const ObjectBuildOptions& opt = {});

}  // namespace funco::object
