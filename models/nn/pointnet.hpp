#pragma once
// PointNet++-style point-set building blocks for the object encoder: canonical point order,
// normalisation (centre + scale), one set-abstraction level (farthest-point sampling → kNN / ball
// group → shared MLP on relative coordinates → max-pool) and a differentiable Chamfer distance.
#include <array>
#include <cstdint>
#include <vector>

#include "models/nn/modules.hpp"

namespace funco::nn {

// Sorts the rows of a point set [N, 3] lexicographically by (x, y, z). FPS starts at row 0 and ball
// grouping takes the first hits by index, so running them on the sorted set makes every result a
// function of the point *set*, not of the order the points came in.
Tensor canonical_order(const Tensor& points);

struct NormalizedCloud {
  Tensor points;                    // [N, 3]: (p − origin) / scale
  std::array<float, 3> origin{};    // centroid of the input
  float scale = 1;                  // max distance from the centroid (bounding-sphere radius)
};
// Centres on the centroid and divides by the largest distance to it. Throws std::invalid_argument on a
// wrong shape, non-finite coordinates or a degenerate (single-point) cloud.
NormalizedCloud normalize_cloud(const Tensor& points);

struct SetAbstractionConfig {
  int64_t centres = 25;        // patches
  int64_t group = 32;          // points per group
  float radius = 0;            // > 0: ball query of this radius; 0: k nearest neighbours
  float local_scale = 4;       // relative coordinates are multiplied by this before the MLP (patch ≈ unit size)
  std::vector<int64_t> mlp{64, 128, 256};  // shared per-point MLP widths (input 3 is implicit)
  int64_t out = 64;            // feature width after the post-pool linear layer
};

// One set-abstraction level. points [B, N, 3] → centres [B, M, 3] (points chosen by FPS) and
// features [B, M, out].
class SetAbstraction : public Module {
 public:
  SetAbstraction(const SetAbstractionConfig& cfg, Rng& rng);
  struct Output {
    Tensor centres;  // [B, M, 3]
    Index groups;    // [B, M, K] indices into the points
    Var features;    // [B, M, out]
  };
  Output operator()(const Tensor& points) const;
  const SetAbstractionConfig& config() const { return cfg_; }

 private:
  SetAbstractionConfig cfg_;
  MLP shared_;   // 3 → mlp..., ReLU after every layer
  Linear post_;  // pooled → out
};

// Symmetric Chamfer distance with squared Euclidean distances:
//   mean_i min_j ‖a_i − b_j‖² + mean_j min_i ‖a_i − b_j‖²
// a [P, 3] / [B, P, 3], b [N, 3] / [B, N, 3] → scalar / [B]. Built from matmul + min, so it has
// gradients to both sets (through the arg-min pairs).
Var chamfer_distance(const Var& a, const Var& b);

}  // namespace funco::nn
