#pragma once
// Mesh checking and the repairs that are safe to do automatically (CGAL Polygon Mesh Processing):
// soup repair (duplicate points/triangles, degenerate triangles), consistent orientation, hole filling,
// re-orientation so the surface bounds a volume. The report says what was found and done per object.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/mesh/mesh.hpp"

namespace funco::object {

// How "inside" is decided for this mesh: ray parity (CGAL Side_of_triangle_mesh) needs a closed surface
// that bounds a volume; otherwise the generalised winding number of the surface (> 0.5 = inside).
enum class InsideMethod : int { kRay = 0, kWinding = 1 };
const char* to_string(InsideMethod m);

struct RepairReport {
  size_t input_vertices = 0, input_triangles = 0;
  size_t output_vertices = 0, output_triangles = 0;
  size_t soup_triangles_removed = 0;    // duplicate / degenerate triangles dropped by the soup repair
  bool orientation_consistent = true;   // orient_polygon_soup managed without splitting non-manifold vertices
  size_t components = 0;
  bool closed_before = false;           // closed after soup repair + orientation, before hole filling
  size_t holes_filled = 0;
  size_t holes_failed = 0;
  size_t hole_triangles_added = 0;
  bool closed = false;                  // final
  bool bounded_volume_before = false;   // does_bound_a_volume once closed, before re-orientation
  bool self_intersecting = false;       // checked only for meshes with several components
  bool reoriented = false;              // some components were flipped outward
  bool bounds_volume = false;           // final
  InsideMethod inside = InsideMethod::kWinding;
  std::vector<std::string> actions;     // human-readable list of what was changed

  bool repaired() const { return !actions.empty(); }
  nlohmann::json to_json() const;
  static RepairReport from_json(const nlohmann::json& j);  // nlohmann exceptions on missing keys
};

struct RepairResult {
  TriMesh mesh;
  RepairReport report;
};

// Never throws for a bad surface: whatever cannot be repaired is reported (inside = kWinding).
RepairResult repair_mesh(const TriMesh& input);

}  // namespace funco::object
