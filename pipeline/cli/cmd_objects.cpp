// `funco objects`: build/check the cached object models of the split and print one line per object.
// `funco cloud`: depth + mask + intrinsics -> centred object point cloud (.xyz).
#include <algorithm>
#include <map>
#include <sstream>

#include "datasets/object/split.hpp"
#include "models/object/camera.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/error.hpp"
#include "stages/objects.hpp"

namespace funco::cli {
namespace {

Registrar reg("objects", "build and check object models (repair, mass, samples, SDF), cached per object",
              [](CLI::App& sub, Globals& g) {
  struct Opts {
    bool all = false, force = false;
    std::vector<std::string> names;
    int resolution = object::kDefaultSdfResolution;
    size_t samples = object::kDefaultSurfaceSamples;
  };
  static Opts o;
  sub.add_flag("--all", o.all, "every object of the split (default when no --object is given)");
  sub.add_option("--object", o.names, "object name, e.g. ycb+lemon (repeatable)");
  sub.add_option("--resolution", o.resolution, "SDF cells along the longest axis")->check(CLI::Range(8, 512));
  sub.add_option("--samples", o.samples, "surface samples per object")->check(CLI::Range(size_t(1), size_t(1) << 24));
  sub.add_flag("--force", o.force, "rebuild even when the cache is fresh");
  sub.callback([&g] {
    for (const auto& n : o.names) object::mesh_path({}, n);  // a malformed name is reported before a missing data folder
    const auto data = g.data_dir();
    std::vector<object::ObjectEntry> entries;
    if (o.names.empty()) entries = object::read_split(data);
    for (const auto& n : o.names) {
      object::ObjectEntry e;
      bool found = false;
      for (auto& s : object::read_split(data))
        if (s.name == n) e = s, found = true;
      if (!found) e = object::find_object(data, n);  // InputError for unknown names without a mesh
      entries.push_back(e);
    }
    stages::ObjectsOptions opt;
    opt.build.sdf.resolution = o.resolution;
    opt.build.samples = o.samples;
    opt.jobs = g.jobs;
    opt.force = o.force;
    auto results = stages::run_objects_stage(g.cache_dir(), entries, opt);
    nlohmann::json out = {{"stage", "objects"}, {"resolution", o.resolution}, {"objects", nlohmann::json::array()}};
    std::map<std::string, int> counts;
    std::ostringstream text;
    std::vector<std::string> errors;
    for (const auto& r : results) {
      out["objects"].push_back(r.to_json());
      counts[r.status]++;
      std::string line;
      if (r.status == "missing" || r.status == "error") {
        line = strprintf("%-28s %-8s %-8s %s\n", r.entry.name.c_str(), r.entry.split.c_str(), r.status.c_str(),
                         r.status == "missing" ? r.entry.mesh_path.c_str() : r.error.c_str());
        if (r.status == "error") errors.push_back(r.error);
      } else {
        const auto& s = r.summary;
        line = strprintf("%-28s %-8s %-8s tris %6zu  vol %9.3e m3  mass %7.4f kg  scale %.4f m  sdf %3d  err %.2e m%s\n",
                      r.entry.name.c_str(), r.entry.split.c_str(), r.status.c_str(), s["triangles"].get<size_t>(), s["volume"].get<double>(),
                      s["mass"].get<double>(), s["scale"].get<double>(), s["sdf_resolution"].get<int>(), s["max_sdf_error"].get<double>(),
                      r.rebuilt ? "  (built)" : "");
      }
      text << line;
    }
    out["counts"] = counts;
    text << "objects:";
    for (auto& [k, v] : counts) text << " " << k << " " << v;
    text << "\n";
    emit(g, out, text.str());
    if (!errors.empty()) {
      const std::string what = std::to_string(errors.size()) + " object(s) failed, first: " + errors.front();
      // A failed write (disk full) is ours to report as an internal failure (exit 1); bad meshes are input (2).
      for (const auto& r : results)
        if (r.internal_error) throw std::runtime_error(what);
      throw InputError(what);
    }
  });
});

Registrar reg_cloud("cloud", "depth PNG + mask PNG + intrinsics JSON -> centred object point cloud (.xyz)", [](CLI::App& sub, Globals& g) {
  struct Opts {
    std::string depth, mask, intrinsics, out;
    object::CloudOptions cloud;
  };
  static Opts o;
  sub.add_option("--depth", o.depth, "16-bit depth PNG")->required();
  sub.add_option("--mask", o.mask, "8-bit mask PNG (non-zero = object); optional");
  sub.add_option("--intrinsics", o.intrinsics, "intrinsics JSON (docs/objects.md)")->required();
  sub.add_option("--out", o.out, "output .xyz file")->required();
  sub.add_option("--voxel", o.cloud.voxel, "down-sampling voxel (m), 0 = off")->check(CLI::Range(0.0, 1.0));
  sub.add_option("--outlier-radius", o.cloud.outlier_radius, "outlier radius (m), 0 = 3 x voxel")->check(CLI::Range(0.0, 1.0));
  sub.add_option("--min-neighbors", o.cloud.min_neighbors, "neighbours needed within the radius")->check(CLI::Range(0, 1000));
  sub.add_option("--min-depth", o.cloud.min_depth, "nearest valid depth (m)")->check(CLI::Range(0.0, 100.0));
  sub.add_option("--max-depth", o.cloud.max_depth, "farthest valid depth (m)")->check(CLI::Range(0.0, 100.0));
  sub.callback([&g] {
    // Cells of a micrometre would not fit the grid's integer coordinates; 0 stays "off".
    for (auto [flag, v] : {std::pair{"--voxel", o.cloud.voxel}, std::pair{"--outlier-radius", o.cloud.outlier_radius}})
      if (v > 0 && v < 1e-5) throw InputError(strprintf("%s: %g m is below 1e-5 m (0 turns it off)", flag, v));
    if (o.cloud.min_depth >= o.cloud.max_depth)
      throw InputError(strprintf("--min-depth %g must be below --max-depth %g", o.cloud.min_depth, o.cloud.max_depth));
    auto cloud = object::cloud_from_files(o.depth, o.mask, o.intrinsics, o.cloud);
    if (cloud.points.empty()) throw InputError(o.depth + ": no valid object pixels (check mask and depth range)");
    object::save_xyz(o.out, cloud);
    nlohmann::json out = {{"out", o.out},
                          {"points", cloud.points.size()},
                          {"raw_points", cloud.raw_points},
                          {"after_voxel", cloud.after_voxel},
                          {"after_outliers", cloud.after_outliers},
                          {"offset", {cloud.offset.x(), cloud.offset.y(), cloud.offset.z()}}};
    std::ostringstream text;
    text << o.out << ": " << cloud.points.size() << " points (raw " << cloud.raw_points << ", voxel " << cloud.after_voxel
         << ", after outliers " << cloud.after_outliers << "), centroid offset " << cloud.offset.transpose() << "\n";
    emit(g, out, text.str());
  });
});

}  // namespace
}  // namespace funco::cli
