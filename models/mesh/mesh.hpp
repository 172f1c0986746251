#pragma once
// Triangle meshes of hands and objects: an indexed vertex/triangle list (metres), loading from mesh files
// (assimp: STL, OBJ, PLY, DAE, ...), procedural primitives with known volume and inertia (URDF <box>,
// <cylinder>, <sphere> geometry, the analytic objects, tests), and an ASCII STL writer.
#include <array>
#include <filesystem>
#include <string_view>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "models/geometry/pose.hpp"

namespace funco {

struct TriMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;  // counter-clockwise seen from outside when oriented

  size_t num_vertices() const { return vertices.size(); }
  size_t num_triangles() const { return triangles.size(); }
  Eigen::Vector3d corner(size_t t, int k) const { return vertices[size_t(triangles[t][k])]; }
  bool empty() const { return triangles.empty(); }
  double triangle_area(size_t t) const {
    return 0.5 * (corner(t, 1) - corner(t, 0)).cross(corner(t, 2) - corner(t, 0)).norm();
  }
  double area() const;
  Eigen::AlignedBox3d bbox() const;
  void append(const TriMesh& other, const Pose& T = Pose::identity());  // other's vertices mapped through T
};

struct MeshImport {
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();  // per axis (URDF <mesh scale>); a mirroring scale keeps outward winding
  // true: weld vertices with bit-identical positions (STL stores each triangle's corners separately; objects need
  // one index per surface point for repair and the SDF). false: assimp's join, which keeps corners with different
  // normals apart (hand meshes, as their capsule fits and renders were made).
  bool weld_positions = true;
};

// Loads every triangle of every mesh in the file (assimp; node transforms applied, COLLADA files taken as
// z-up like URDF meshes). InputError naming the file when it is missing, cannot be read, holds no triangles,
// or has non-finite coordinates.
TriMesh load_mesh(const std::filesystem::path& path, const MeshImport& opt = {});
// The same on the bytes of a self-contained mesh file already read from `path` (its extension names the format), so
// a caller can hash exactly what it parses.
TriMesh load_mesh(std::string_view bytes, const std::filesystem::path& path, const MeshImport& opt = {});

// Drops triangles with a repeated vertex index (zero area by construction) and unused vertices.
// Returns the number of triangles dropped.
size_t remove_degenerate_triangles(TriMesh& mesh);

// Procedural closed, outward-oriented primitives centred at the origin.
TriMesh make_box(const Eigen::Vector3d& size);                         // 12 triangles, vertex i at (±, ±, ±) by its bits
TriMesh make_sphere(double radius, int subdivisions = 4);              // icosphere, vertices on the sphere
TriMesh make_cylinder(double radius, double height, int segments = 64);  // axis z, capped

// Writes an ASCII STL (for tests and debugging), atomically.
void save_stl(const std::filesystem::path& path, const TriMesh& mesh);

}  // namespace funco
