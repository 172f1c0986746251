#pragma once
// Triangle meshes of objects: an indexed vertex/triangle list (metres, object frame), loading from mesh
// files (assimp: STL, OBJ, PLY, ...) with exact-position vertex welding, and procedural primitives with
// known volume and inertia for tests and the demo.
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace funco::object {

struct TriMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;  // counter-clockwise seen from outside when oriented

  size_t num_vertices() const { return vertices.size(); }
  size_t num_triangles() const { return triangles.size(); }
  Eigen::Vector3d corner(size_t t, int k) const { return vertices[size_t(triangles[t][k])]; }
  double area() const;
  Eigen::AlignedBox3d bbox() const;
};

// Loads every triangle of every mesh in the file (assimp), welding vertices with bit-identical positions
// (STL stores each triangle's corners separately). InputError naming the file when it cannot be read,
// holds no triangles, or has non-finite coordinates.
TriMesh load_mesh(const std::filesystem::path& path);

// Drops triangles with a repeated vertex index (zero area by construction) and unused vertices.
// Returns the number of triangles dropped.
size_t remove_degenerate_triangles(TriMesh& mesh);

// Procedural closed, outward-oriented primitives centred at the origin.
TriMesh make_box(const Eigen::Vector3d& size);                         // 12 triangles
TriMesh make_sphere(double radius, int subdivisions = 4);              // icosphere, vertices on the sphere
TriMesh make_cylinder(double radius, double height, int segments = 64);  // axis z, capped


// Writes an ASCII STL (for tests and debugging), atomically.
void save_stl(const std::filesystem::path& path, const TriMesh& mesh);

}  // namespace funco::object
