#pragma once
// Area-weighted random surface samples with normals (deterministic for a seed), and the object scale.
#include <cstdint>
#include <vector>

#include "models/mesh/mesh.hpp"

namespace funco::object {

inline constexpr size_t kDefaultSurfaceSamples = 65536;

struct SurfaceSamples {
  std::vector<float> points;   // N x 3, row-major, object frame (m)
  std::vector<float> normals;  // N x 3, unit outward face normals of the sampled triangles
  size_t size() const { return points.size() / 3; }
};

// Triangles are picked with probability proportional to area, points uniformly inside them
// (sqrt barycentric trick). Zero-area triangles are never picked.
SurfaceSamples sample_surface(const TriMesh& mesh, size_t n = kDefaultSurfaceSamples, uint64_t seed = 0x5eed);

// Object scale = bounding radius about the object-frame origin: the largest distance of a surface
// sample from (0,0,0). Translations of part poses are divided by it (docs/design.md §6).
double object_scale(const SurfaceSamples& samples);

}  // namespace funco::object
