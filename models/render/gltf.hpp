#pragma once
// Binary glTF 2.0 (.glb) writer: triangle meshes and point sets with one flat colour each, grouped into scenes,
// for opening a grasp in any standard 3D tool (Blender, three.js, MeshLab, online viewers). Positions are written in
// world coordinates (metres, nodes carry no transform); normals are left out, so viewers shade flat, as the spec
// asks of them.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace funco::gltf {

using Rgba = std::array<float, 4>;  // linear RGB + alpha, each in [0, 1]

class GlbWriter {
 public:
  explicit GlbWriter(std::string generator) : generator_(std::move(generator)) {}
  // A node with a triangle mesh (vertices, counter-clockwise triangles); returns the node index.
  // std::invalid_argument for no vertices or a triangle index out of range.
  int add_mesh(const std::string& name, const std::vector<Eigen::Vector3d>& vertices,
               const std::vector<std::array<int, 3>>& triangles, const Rgba& colour);
  // A node with a POINTS primitive.
  int add_points(const std::string& name, const std::vector<Eigen::Vector3d>& points, const Rgba& colour);
  // A scene of these nodes (the first scene is the one viewers open); `extras` is JSON text stored in the scene.
  void add_scene(const std::string& name, const std::vector<int>& nodes, const std::string& extras_json = "{}");
  // The .glb bytes. std::invalid_argument when there is no scene or a scene names a node that does not exist.
  std::string bytes() const;

 private:
  struct Primitive {
    std::string name;
    int positions = -1, indices = -1;  // accessor indices (-1: none)
    int mode = 4;                      // 4 triangles, 0 points
    int material = -1;
  };
  struct Scene {
    std::string name;
    nlohmann::json extras;
    std::vector<int> nodes;
  };
  int add_accessor(const void* data, size_t bytes, size_t count, bool floats, const Eigen::Vector3f* lo,
                   const Eigen::Vector3f* hi, int target);
  int add_material(const Rgba& colour);
  std::string generator_;
  std::string bin_;                    // the BIN chunk, every view 4-byte aligned
  std::vector<nlohmann::json> accessors_, views_, materials_;
  std::vector<Primitive> nodes_;       // one node = one mesh = one primitive
  std::vector<Scene> scenes_;
};

}  // namespace funco::gltf
