#include "models/object/exact.hpp"

#include <cmath>

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>

// Inside tests (ray parity) need robust predicates: EPICK. Distances are constructions anyway and
// run several times faster on the plain double kernel, over a triangle soup (non-manifold faces included).
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
using Primitive = CGAL::AABB_face_graph_triangle_primitive<Mesh>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
using Side = CGAL::Side_of_triangle_mesh<Mesh, K, CGAL::Default, Tree>;
using SK = CGAL::Simple_cartesian<double>;
using SoupIt = std::vector<SK::Triangle_3>::const_iterator;
using SoupTree = CGAL::AABB_tree<CGAL::AABB_traits<SK, CGAL::AABB_triangle_primitive<SK, SoupIt>>>;

namespace funco::object {

double winding_number(const TriMesh& mesh, const Eigen::Vector3d& p) {
  double sum = 0;
  for (size_t t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3d a = mesh.corner(t, 0) - p, b = mesh.corner(t, 1) - p, c = mesh.corner(t, 2) - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double det = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    sum += 2.0 * std::atan2(det, den);
  }
  return sum / (4.0 * M_PI);
}

struct ExactSdf::Impl {
  TriMesh source;  // kept for winding numbers
  std::vector<SK::Triangle_3> soup;
  SoupTree dist_tree;
  Mesh mesh;
  Tree tree;
  std::unique_ptr<Side> side;
  InsideMethod method;
};

ExactSdf::ExactSdf(const TriMesh& m, InsideMethod inside) : impl_(std::make_unique<Impl>()) {
  impl_->method = inside;
  if (inside == InsideMethod::kWinding) impl_->source = m;
  impl_->soup.reserve(m.num_triangles());
  for (size_t t = 0; t < m.num_triangles(); ++t) {
    auto P = [&](int k) { const Eigen::Vector3d v = m.corner(t, k); return SK::Point_3(v.x(), v.y(), v.z()); };
    impl_->soup.emplace_back(P(0), P(1), P(2));
  }
  impl_->dist_tree.insert(impl_->soup.cbegin(), impl_->soup.cend());
  impl_->dist_tree.build();
  impl_->dist_tree.accelerate_distance_queries();
  if (inside == InsideMethod::kWinding) return;
  std::vector<Mesh::Vertex_index> vs;
  vs.reserve(m.num_vertices());
  for (const auto& v : m.vertices) vs.push_back(impl_->mesh.add_vertex(Point(v.x(), v.y(), v.z())));
  for (const auto& t : m.triangles) {
    // add_face refuses non-manifold configurations; such faces still matter for distance, so they
    // go into the tree via a separate disconnected copy.
    auto f = impl_->mesh.add_face(vs[size_t(t[0])], vs[size_t(t[1])], vs[size_t(t[2])]);
    if (f == Mesh::null_face()) {
      auto a = impl_->mesh.add_vertex(Point(m.vertices[size_t(t[0])].x(), m.vertices[size_t(t[0])].y(), m.vertices[size_t(t[0])].z()));
      auto b = impl_->mesh.add_vertex(Point(m.vertices[size_t(t[1])].x(), m.vertices[size_t(t[1])].y(), m.vertices[size_t(t[1])].z()));
      auto c = impl_->mesh.add_vertex(Point(m.vertices[size_t(t[2])].x(), m.vertices[size_t(t[2])].y(), m.vertices[size_t(t[2])].z()));
      impl_->mesh.add_face(a, b, c);
    }
  }
  impl_->tree.insert(faces(impl_->mesh).first, faces(impl_->mesh).second, impl_->mesh);
  impl_->tree.build();
  impl_->side = std::make_unique<Side>(impl_->tree);
}

ExactSdf::~ExactSdf() = default;

InsideMethod ExactSdf::inside_method() const { return impl_->method; }

double ExactSdf::distance(const Eigen::Vector3d& p) const {
  return std::sqrt(impl_->dist_tree.squared_distance(SK::Point_3(p.x(), p.y(), p.z())));
}

double ExactSdf::distance(const Eigen::Vector3d& p, Eigen::Vector3d& hint) const {
  // The hint (closest point of a nearby query) bounds the initial search sphere.
  SK::Point_3 c = impl_->dist_tree.closest_point(SK::Point_3(p.x(), p.y(), p.z()), SK::Point_3(hint.x(), hint.y(), hint.z()));
  hint = Eigen::Vector3d(c.x(), c.y(), c.z());
  return (hint - p).norm();
}

Eigen::Vector3d ExactSdf::closest_point(const Eigen::Vector3d& p) const {
  SK::Point_3 c = impl_->dist_tree.closest_point(SK::Point_3(p.x(), p.y(), p.z()));
  return {c.x(), c.y(), c.z()};
}

bool ExactSdf::inside(const Eigen::Vector3d& p) const {
  if (impl_->method == InsideMethod::kRay) return (*impl_->side)(Point(p.x(), p.y(), p.z())) == CGAL::ON_BOUNDED_SIDE;
  return winding_number(impl_->source, p) > 0.5;
}

}  // namespace funco::object
