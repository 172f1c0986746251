#include "models/mesh/mesh.hpp"

#include <cmath>
#include <map>
#include <sstream>
#include <unordered_map>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco {

double TriMesh::area() const {
  double a = 0;
  for (size_t t = 0; t < triangles.size(); ++t) a += triangle_area(t);
  return a;
}

Eigen::AlignedBox3d TriMesh::bbox() const {
  Eigen::AlignedBox3d b;
  for (const auto& v : vertices) b.extend(v);
  return b;
}

void TriMesh::append(const TriMesh& other, const Pose& T) {
  const int base = int(vertices.size());
  for (const auto& v : other.vertices) vertices.push_back(T * v);
  for (const auto& t : other.triangles) triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
}

namespace {

struct KeyHash {
  size_t operator()(const std::array<double, 3>& k) const { return size_t(funco::hash64(k.data(), sizeof k)); }
};

// Reads with read(importer, flags) -> aiScene* (a file or a buffer) and converts every triangle.
template <class Read>
TriMesh import_mesh(const std::filesystem::path& path, const MeshImport& opt, Read read) {
  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);  // URDF meshes are already z-up
  // assimp's join compares normals too, so an STL's corners (per-face normals) would stay apart: objects weld by
  // position below instead.
  const unsigned flags = aiProcess_Triangulate | aiProcess_PreTransformVertices |
                         (opt.weld_positions ? 0u : unsigned(aiProcess_JoinIdenticalVertices));
  const aiScene* scene = read(importer, flags);
  if (!scene || !scene->mRootNode) fail_input(path.string(), std::string("cannot read mesh: ") + importer.GetErrorString());
  TriMesh mesh;
  std::unordered_map<std::array<double, 3>, int, KeyHash> welded;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    std::vector<int> index(am->mNumVertices);  // assimp's vertex -> ours
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& p = am->mVertices[v];
      std::array<double, 3> xyz{p.x * opt.scale.x(), p.y * opt.scale.y(), p.z * opt.scale.z()};
      if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2]))
        fail_input(path.string(), "non-finite vertex coordinate (vertex " + std::to_string(v) + ")");
      index[v] = int(mesh.vertices.size());
      if (opt.weld_positions) {
        for (double& c : xyz) c += 0.0;  // -0 and +0 weld together
        index[v] = welded.emplace(xyz, index[v]).first->second;
      }
      if (index[v] == int(mesh.vertices.size())) mesh.vertices.emplace_back(xyz[0], xyz[1], xyz[2]);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines carry no surface
      std::array<int, 3> tri{};
      for (int k = 0; k < 3; ++k) tri[size_t(k)] = index[face.mIndices[k]];
      if (opt.scale.prod() < 0) std::swap(tri[1], tri[2]);  // a mirroring scale flips the winding
      mesh.triangles.push_back(tri);
    }
  }
  if (mesh.triangles.empty()) fail_input(path.string(), "mesh holds no triangles");
  return mesh;
}

}  // namespace

TriMesh load_mesh(const std::filesystem::path& path, const MeshImport& opt) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fail_input(path.string(), "mesh file not found");
  return import_mesh(path, opt, [&](Assimp::Importer& im, unsigned flags) { return im.ReadFile(path.string(), flags); });
}

TriMesh load_mesh(std::string_view bytes, const std::filesystem::path& path, const MeshImport& opt) {
  const std::string hint = path.extension().string().substr(path.has_extension() ? 1 : 0);  // "stl"
  return import_mesh(path, opt, [&](Assimp::Importer& im, unsigned flags) {
    return im.ReadFileFromMemory(bytes.data(), bytes.size(), flags, hint.c_str());
  });
}

size_t remove_degenerate_triangles(TriMesh& mesh) {
  size_t before = mesh.triangles.size();
  std::erase_if(mesh.triangles, [](const std::array<int, 3>& t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; });
  std::vector<int> remap(mesh.vertices.size(), -1);
  std::vector<Eigen::Vector3d> kept;
  for (auto& t : mesh.triangles)
    for (int& i : t) {
      if (remap[size_t(i)] < 0) {
        remap[size_t(i)] = int(kept.size());
        kept.push_back(mesh.vertices[size_t(i)]);
      }
      i = remap[size_t(i)];
    }
  mesh.vertices = std::move(kept);
  return before - mesh.triangles.size();
}

TriMesh make_box(const Eigen::Vector3d& size) {
  TriMesh m;
  const Eigen::Vector3d h = size / 2;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(), (i & 4 ? 1 : -1) * h.z());
  // One quad per face, counter-clockwise seen from outside, split along its first corner.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (auto& q : quads) {
    m.triangles.push_back({q[0], q[1], q[2]});
    m.triangles.push_back({q[0], q[2], q[3]});
  }
  return m;
}

TriMesh make_sphere(double radius, int subdivisions) {
  TriMesh m;
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                       {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                                       {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[size_t(a)] + v[size_t(b)]).normalized());
      return mid[key] = int(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> nf;
    for (auto [a, b, c] : f) {
      int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      nf.push_back({a, ab, ca});
      nf.push_back({b, bc, ab});
      nf.push_back({c, ca, bc});
      nf.push_back({ab, bc, ca});
    }
    f = std::move(nf);
  }
  for (auto& p : v) m.vertices.push_back(p * radius);
  m.triangles = std::move(f);
  return m;
}

TriMesh make_cylinder(double radius, double height, int segments) {
  TriMesh m;
  const double h = height / 2;
  for (int i = 0; i < segments; ++i) {
    double a = 2 * M_PI * i / segments;
    m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), -h);
    m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), h);
  }
  int bottom = int(m.vertices.size());
  m.vertices.emplace_back(0, 0, -h);
  int top = bottom + 1;
  m.vertices.emplace_back(0, 0, h);
  for (int i = 0; i < segments; ++i) {
    int j = (i + 1) % segments;
    int b0 = 2 * i, t0 = 2 * i + 1, b1 = 2 * j, t1 = 2 * j + 1;
    m.triangles.push_back({b0, b1, t1});
    m.triangles.push_back({b0, t1, t0});
    m.triangles.push_back({bottom, b1, b0});
    m.triangles.push_back({top, t0, t1});
  }
  return m;
}

void save_stl(const std::filesystem::path& path, const TriMesh& mesh) {
  std::ostringstream s;
  s.precision(17);
  s << "solid funco\n";
  for (size_t t = 0; t < mesh.num_triangles(); ++t) {
    Eigen::Vector3d n = (mesh.corner(t, 1) - mesh.corner(t, 0)).cross(mesh.corner(t, 2) - mesh.corner(t, 0));
    if (n.norm() > 0) n.normalize();
    s << " facet normal " << n.x() << " " << n.y() << " " << n.z() << "\n  outer loop\n";
    for (int k = 0; k < 3; ++k) s << "   vertex " << mesh.corner(t, k).x() << " " << mesh.corner(t, k).y() << " " << mesh.corner(t, k).z() << "\n";
    s << "  endloop\n endfacet\n";
  }
  s << "endsolid funco\n";
  write_file_atomic(path, s.str());
}

}  // namespace funco
