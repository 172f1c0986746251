#include "models/object/repair.hpp"

#include "models/object/mass.hpp"

#include <cmath>
#include <numeric>

#include <CGAL/Delaunay_triangulation_cell_base_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/stitch_borders.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>

namespace PMP = CGAL::Polygon_mesh_processing;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;

// Hole filling without address order. triangulate_hole searches a 3D Delaunay triangulation of the hole's
// points and keeps the first of equally weighted patches (exact ties are common on flat, symmetric rims such
// as a tube's cap). Its candidates come in the order of the triangulation's edge iterator, which picks each
// edge's cell by comparing cell handles, i.e. heap addresses: the patch depended on what the process had
// allocated before (contactdb+toothpaste differed after another object). CGAL's own remedy (Mesh_3) is a cell
// type with a time stamp, which makes the handles compare by creation order; the cell type is fixed by the
// geometric traits, so the hole filler gets these traits, equal to K, and its cells get a stamp.
namespace funco::object::detail {
struct HoleFillTraits : K {};
}  // namespace funco::object::detail
using funco::object::detail::HoleFillTraits;

namespace CGAL {
template <class Cb>
class Delaunay_triangulation_cell_base_3<HoleFillTraits, Cb> : public Delaunay_triangulation_cell_base_3<K, Cb> {
  using Base = Delaunay_triangulation_cell_base_3<K, Cb>;

 public:
  using Has_timestamp = Tag_true;  // read by Compact_container: compare handles by time_stamp()
  template <typename TDS2>
  struct Rebind_TDS {
    using Other = Delaunay_triangulation_cell_base_3<HoleFillTraits, typename Cb::template Rebind_TDS<TDS2>::Other>;
  };
  using Base::Base;
  Delaunay_triangulation_cell_base_3() = default;
  // A copy is another cell: it gets its own stamp (-1 = "assign the next one"), never its source's.
  Delaunay_triangulation_cell_base_3(const Delaunay_triangulation_cell_base_3& c) : Base(c) {}
  Delaunay_triangulation_cell_base_3& operator=(const Delaunay_triangulation_cell_base_3& c) {
    Base::operator=(c);
    return *this;
  }
  std::size_t time_stamp() const { return stamp_; }
  void set_time_stamp(std::size_t s) { stamp_ = s; }

 private:
  std::size_t stamp_ = std::size_t(-1);
};
}  // namespace CGAL

namespace funco::object {

const char* to_string(InsideMethod m) { return m == InsideMethod::kRay ? "ray" : "winding"; }

nlohmann::json RepairReport::to_json() const {
  return {{"input_vertices", input_vertices},
          {"input_triangles", input_triangles},
          {"output_vertices", output_vertices},
          {"output_triangles", output_triangles},
          {"soup_triangles_removed", soup_triangles_removed},
          {"orientation_consistent", orientation_consistent},
          {"components", components},
          {"closed_before", closed_before},
          {"holes_filled", holes_filled},
          {"holes_failed", holes_failed},
          {"hole_triangles_added", hole_triangles_added},
          {"closed", closed},
          {"bounded_volume_before", bounded_volume_before},
          {"reoriented", reoriented},
          {"self_intersecting", self_intersecting},
          {"bounds_volume", bounds_volume},
          {"inside_method", to_string(inside)},
          {"actions", actions}};
}

RepairReport RepairReport::from_json(const nlohmann::json& j) {
  RepairReport r;
  r.input_vertices = j.at("input_vertices"), r.input_triangles = j.at("input_triangles");
  r.output_vertices = j.at("output_vertices"), r.output_triangles = j.at("output_triangles");
  r.soup_triangles_removed = j.at("soup_triangles_removed");
  r.orientation_consistent = j.at("orientation_consistent");
  r.components = j.at("components");
  r.closed_before = j.at("closed_before");
  r.holes_filled = j.at("holes_filled"), r.holes_failed = j.at("holes_failed");
  r.hole_triangles_added = j.at("hole_triangles_added");
  r.closed = j.at("closed");
  r.bounded_volume_before = j.at("bounded_volume_before");
  r.self_intersecting = j.at("self_intersecting");
  r.reoriented = j.at("reoriented");
  r.bounds_volume = j.at("bounds_volume");
  r.inside = j.at("inside_method").get<std::string>() == "ray" ? InsideMethod::kRay : InsideMethod::kWinding;
  r.actions = j.at("actions").get<std::vector<std::string>>();
  return r;
}

RepairResult repair_mesh(const TriMesh& input) {
  RepairResult out;
  RepairReport& r = out.report;
  r.input_vertices = input.num_vertices();
  r.input_triangles = input.num_triangles();

  std::vector<Point> points;
  points.reserve(input.num_vertices());
  for (const auto& v : input.vertices) points.emplace_back(v.x(), v.y(), v.z());
  std::vector<std::vector<size_t>> polygons;
  polygons.reserve(input.num_triangles());
  for (const auto& t : input.triangles) polygons.push_back({size_t(t[0]), size_t(t[1]), size_t(t[2])});

  PMP::repair_polygon_soup(points, polygons);
  r.soup_triangles_removed = r.input_triangles - polygons.size();
  if (r.soup_triangles_removed) r.actions.push_back("removed " + std::to_string(r.soup_triangles_removed) + " duplicate/degenerate triangles");
  // Returns false when non-manifold vertices had to be duplicated to orient the soup.
  r.orientation_consistent = PMP::orient_polygon_soup(points, polygons);
  if (!r.orientation_consistent) r.actions.push_back("split non-manifold vertices to orient consistently");

  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
  // Coincident border edges left over from the soup (e.g. seams split by orientation) are glued back.
  if (!CGAL::is_closed(mesh)) {
    size_t before = mesh.number_of_halfedges();
    PMP::stitch_borders(mesh);
    mesh.collect_garbage();
    if (mesh.number_of_halfedges() != before) r.actions.push_back("stitched coincident border edges");
  }
  r.closed_before = CGAL::is_closed(mesh);

  if (!r.closed_before) {
    std::vector<Mesh::Halfedge_index> cycles;
    PMP::extract_boundary_cycles(mesh, std::back_inserter(cycles));
    for (auto h : cycles) {
      if (!mesh.is_border(h)) continue;  // an earlier fill may have consumed it
      std::vector<Mesh::Face_index> added;
      PMP::triangulate_hole(mesh, h, std::back_inserter(added), CGAL::parameters::geom_traits(HoleFillTraits()));
      if (added.empty()) ++r.holes_failed;
      else ++r.holes_filled, r.hole_triangles_added += added.size();
    }
    if (r.holes_filled)
      r.actions.push_back("filled " + std::to_string(r.holes_filled) + " holes with " + std::to_string(r.hole_triangles_added) + " triangles");
  }
  r.closed = CGAL::is_closed(mesh);

  // Flat closed components (e.g. a triangle and its reverse twin) bound no volume but break the
  // volume predicates: drop them. Flatness is scale-free: |V| <= 1e-6 A^1.5 (a sphere has 0.094).
  auto fcc = mesh.add_property_map<Mesh::Face_index, std::size_t>("f:cc").first;
  auto component_stats = [&](size_t n, std::vector<double>& vol, std::vector<double>& area) {
    vol.assign(n, 0.0), area.assign(n, 0.0);
    for (auto f : mesh.faces()) {
      auto h = mesh.halfedge(f);
      const Point &a = mesh.point(mesh.source(h)), &b = mesh.point(mesh.target(h)), &c = mesh.point(mesh.target(mesh.next(h)));
      Eigen::Vector3d A(a.x(), a.y(), a.z()), B(b.x(), b.y(), b.z()), C(c.x(), c.y(), c.z());
      vol[fcc[f]] += A.dot(B.cross(C)) / 6.0;
      area[fcc[f]] += 0.5 * (B - A).cross(C - A).norm();
    }
  };
  size_t ncc = PMP::connected_components(mesh, fcc);
  std::vector<double> vol, area;
  component_stats(ncc, vol, area);
  std::vector<size_t> flat;
  for (size_t c = 0; c < ncc; ++c)
    if (std::abs(vol[c]) <= 1e-6 * std::pow(area[c], 1.5)) flat.push_back(c);
  if (!flat.empty() && flat.size() < ncc) {
    PMP::remove_connected_components(mesh, flat, fcc);
    mesh.collect_garbage();
    r.actions.push_back("removed " + std::to_string(flat.size()) + " flat zero-volume components");
    fcc = mesh.property_map<Mesh::Face_index, std::size_t>("f:cc").first;
    ncc = PMP::connected_components(mesh, fcc);
    component_stats(ncc, vol, area);
  }
  r.components = ncc;
  r.closed = CGAL::is_closed(mesh);

  // does_bound_a_volume presumes no intersections; with several components check them (touching or
  // interpenetrating parts, e.g. buttons pushed into a body), since ray parity miscounts overlaps.
  if (ncc > 1) r.self_intersecting = PMP::does_self_intersect(mesh);
  if (r.closed && !r.self_intersecting) {
    r.bounded_volume_before = PMP::does_bound_a_volume(mesh);
    r.bounds_volume = r.bounded_volume_before;
    if (r.bounds_volume && std::accumulate(vol.begin(), vol.end(), 0.0) < 0) {  // one inward shell
      PMP::reverse_face_orientations(mesh);
      r.reoriented = true;
      r.actions.push_back("flipped inward orientation");
    }
  }
  if (!r.bounded_volume_before) {
    // Union semantics: every component outward on its own. Nested shells then mean overlapping solids
    // (a button inside a body), which the winding number (> 0.5 = inside any) handles.
    std::vector<Mesh::Face_index> flip;
    for (auto f : mesh.faces())
      if (vol[fcc[f]] < 0) flip.push_back(f);
    if (!flip.empty()) {
      PMP::reverse_face_orientations(flip, mesh);
      r.reoriented = true;
      r.actions.push_back("oriented every component outward");
    }
    if (r.closed && !r.self_intersecting) r.bounds_volume = PMP::does_bound_a_volume(mesh);
    if (!r.bounds_volume) r.actions.push_back("components overlap or surface open: inside by winding number");
  }
  r.inside = (r.closed && r.bounds_volume) ? InsideMethod::kRay : InsideMethod::kWinding;

  std::vector<int> vindex(mesh.number_of_vertices() + mesh.number_of_removed_vertices(), -1);
  for (auto v : mesh.vertices()) {
    const Point& p = mesh.point(v);
    vindex[v.idx()] = int(out.mesh.vertices.size());
    out.mesh.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (auto f : mesh.faces()) {
    std::array<int, 3> tri{};
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) tri[size_t(k)] = vindex[v.idx()];
      ++k;
    }
    if (k == 3) out.mesh.triangles.push_back(tri);
  }
  r.output_vertices = out.mesh.num_vertices();
  r.output_triangles = out.mesh.num_triangles();
  return out;
}

}  // namespace funco::object
