#include "models/object/object_model.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "models/object/exact.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"

namespace funco::object {

void check_object_mesh(const TriMesh& m, const std::string& where) {
  if (m.num_triangles() > kMaxObjectTriangles)
    fail_input(where, strprintf("%zu triangles, more than an object may have (%zu)", m.num_triangles(), kMaxObjectTriangles));
  double radius = 0;
  for (const auto& v : m.vertices) {
    if (!v.allFinite()) fail_input(where, "a vertex is not finite");
    radius = std::max(radius, v.norm());
  }
  if (radius > kMaxObjectRadius)
    fail_input(where, strprintf("vertices up to %.4g m from the object frame's origin, beyond %.4g m (object meshes are "
                                "in metres, centred)", radius, kMaxObjectRadius));
}

nlohmann::json SdfCheck::to_json() const {
  return {{"points", points}, {"max_abs_error", max_abs_error}, {"half_diagonal", half_diagonal}, {"sign_errors", sign_errors}};
}

nlohmann::json ObjectModel::summary() const {
  nlohmann::json j = {{"name", name},
                      {"triangles", mesh.num_triangles()},
                      {"vertices", mesh.num_vertices()},
                      {"volume", mass.volume},
                      {"mass", mass.mass},
                      {"com", {mass.com.x(), mass.com.y(), mass.com.z()}},
                      {"inertia_diag", {mass.inertia(0, 0), mass.inertia(1, 1), mass.inertia(2, 2)}},
                      {"mass_method", mass_method},
                      {"scale", scale},
                      {"samples", samples.size()},
                      {"sdf_resolution", *std::max_element(sdf.dims().begin(), sdf.dims().end()) - 1},
                      {"sdf_dims", sdf.dims()},
                      {"voxel", sdf.voxel()},
                      {"max_sdf_error", check.max_abs_error},
                      {"sdf_check", check.to_json()},
                      {"repair", repair.to_json()}};
  if (build_seconds > 0) j["build_seconds"] = build_seconds;  // built by this process, not read from a cache
  return j;
}

static SdfCheck check_sdf(const SdfGrid& grid, const ExactSdf& exact, const SurfaceSamples& s, size_t n, uint64_t seed) {
  SdfCheck c;
  const double h = grid.voxel();
  c.half_diagonal = 0.5 * std::sqrt(3.0) * h;
  std::mt19937_64 rng(seed ^ 0xc0ffee);
  auto uniform = [&rng] { return double(rng() >> 11) * 0x1.0p-53; };
  const Eigen::Vector3d lo = grid.origin(), hi = grid.upper();
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3d p;
    if (i % 2 == 0) {
      p = lo + (hi - lo).cwiseProduct(Eigen::Vector3d(uniform(), uniform(), uniform()));
    } else {  // near the surface, where errors and sign flips would matter
      size_t k = size_t(uniform() * double(s.size())) % s.size();
      Eigen::Vector3d q(s.points[3 * k], s.points[3 * k + 1], s.points[3 * k + 2]);
      Eigen::Vector3d nrm(s.normals[3 * k], s.normals[3 * k + 1], s.normals[3 * k + 2]);
      p = q + (uniform() * 4 - 2) * h * nrm;
    }
    const double ref = exact.signed_distance(p), v = grid.sdf(p);
    c.max_abs_error = std::max(c.max_abs_error, std::abs(v - ref));
    if (std::abs(ref) > 2 * c.half_diagonal && (v < 0) != (ref < 0)) ++c.sign_errors;
    ++c.points;
  }
  return c;
}

ObjectModel build_object_model(const std::string& name, const TriMesh& raw, const ObjectBuildOptions& opt) {
  auto t0 = std::chrono::steady_clock::now();
  ObjectModel m;
  m.name = name;
  RepairResult rr = repair_mesh(raw);
  m.mesh = std::move(rr.mesh);
  m.repair = std::move(rr.report);
  if (m.mesh.num_triangles() == 0 || !(m.mesh.area() > 0)) throw InputError(name + ": mesh has no surface after repair");
  m.samples = sample_surface(m.mesh, opt.samples, opt.seed);
  m.scale = object_scale(m.samples);
  ExactSdf exact(m.mesh, m.repair.inside);
  m.sdf = build_sdf(m.mesh, exact, opt.sdf);
  if (m.repair.inside == InsideMethod::kRay) {
    m.mass = compute_mass_properties(m.mesh, opt.density);
    m.mass_method = "divergence";
  } else {
    m.mass = mass_properties_from_sdf(m.sdf, opt.density, 2);
    m.mass_method = "sdf_grid";
  }
  m.check = check_sdf(m.sdf, exact, m.samples, opt.check_points, opt.seed);
  m.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return m;
}

std::string ObjectModel::serialize() const {
  BinWriter w;
  w.put_str(name);
  w.put_vec(mesh.vertices);
  w.put_vec(mesh.triangles);
  w.put_str(repair.to_json().dump());
  w.put(mass.density), w.put(mass.volume), w.put(mass.mass);
  w.put_raw(mass.com.data(), sizeof(double) * 3);
  w.put_raw(mass.inertia.data(), sizeof(double) * 9);
  w.put_str(mass_method);
  w.put_vec(samples.points);
  w.put_vec(samples.normals);
  w.put(scale);
  sdf.serialize(w);
  w.put(check.points), w.put(check.max_abs_error), w.put(check.half_diagonal), w.put(check.sign_errors);
  return w.bytes();
}

ObjectModel ObjectModel::deserialize(std::string_view bytes, const std::string& where) {
  BinReader r(bytes, where);
  ObjectModel m;
  m.name = r.get_str();
  m.mesh.vertices = r.get_vec<Eigen::Vector3d>();
  m.mesh.triangles = r.get_vec<std::array<int, 3>>();
  for (const auto& t : m.mesh.triangles)
    for (int i : t)
      if (i < 0 || size_t(i) >= m.mesh.vertices.size()) throw CorruptCache(where + ": triangle index out of range");
  try {
    m.repair = RepairReport::from_json(nlohmann::json::parse(r.get_str()));
  } catch (const nlohmann::json::exception& e) {
    throw CorruptCache(where + ": bad repair report: " + e.what());
  }
  m.mass.density = r.get<double>(), m.mass.volume = r.get<double>(), m.mass.mass = r.get<double>();
  r.get_raw(m.mass.com.data(), sizeof(double) * 3);
  r.get_raw(m.mass.inertia.data(), sizeof(double) * 9);
  m.mass_method = r.get_str();
  m.samples.points = r.get_vec<float>();
  m.samples.normals = r.get_vec<float>();
  if (m.samples.points.size() % 3 || m.samples.points.size() != m.samples.normals.size())
    throw CorruptCache(where + ": surface samples and normals disagree");
  m.scale = r.get<double>();
  m.sdf = SdfGrid::deserialize(r);
  m.check.points = r.get<size_t>(), m.check.max_abs_error = r.get<double>(), m.check.half_diagonal = r.get<double>();
  m.check.sign_errors = r.get<size_t>();
  if (!r.at_end()) throw CorruptCache(where + ": trailing bytes");
  return m;
}

}  // namespace funco::object
