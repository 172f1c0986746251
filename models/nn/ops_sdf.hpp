#pragma once
// Differentiable signed-distance lookup for the geometric losses of the grasp model (docs/design.md §10): trilinear
// interpolation of a regular SDF grid with its analytic gradient, one grid per batch entry. Unlike grid_sample
// (one grid, z-fastest, zero gradient where clamped) points outside the grid box get the clamped value PLUS
// their distance to the box, so a loss on |SDF| still pulls far-away points back toward the object.
#include <array>
#include <vector>

#include "models/nn/ops.hpp"

namespace funco::nn {

// Non-owning view of a grid laid out like object::SdfGrid: node (i, j, k) at origin + voxel·(i, j, k),
// value values[i + nx·(j + ny·k)] (x fastest). The data must outlive every Var made from it.
struct SdfView {
  const float* values = nullptr;
  std::array<int, 3> dims{0, 0, 0};
  std::array<float, 3> origin{0, 0, 0};
  float voxel = 0;
};

// points [B, ..., 3] → [B, ...]: entry b uses grids[b] (or grids[0] when there is one grid). Gradient flows
// to the points only (the grid is data). Throws std::invalid_argument naming the op on bad shapes or grids.
Var sdf_lookup(const Var& points, const std::vector<SdfView>& grids);

}  // namespace funco::nn
