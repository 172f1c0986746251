#pragma once
// Object VQ-VAE (docs/design.md §10, object encoder): 512 normalised points → 25 patch centres (FPS) with
// 64-d PointNet++ patch features, each split into 4 × 16-d sub-vectors quantised against ONE
// 1024-entry codebook shared by the four groups (straight-through gradient, codebook loss +
// commitment 0.25, dead-code restarts during training); a per-patch MLP decodes the quantised
// feature + centre into 40 points around the centre, trained with the Chamfer distance to the input.
// The frozen encoder gives the denoiser's conditioning O = quantised features + centres + scale.
#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "models/nn/pointnet.hpp"

namespace funco::nn {

struct VqVaeConfig {
  int64_t num_points = 512;  // points per training cloud (sub-sampled from larger clouds)
  SetAbstractionConfig encoder;  // 25 centres, kNN 32, MLP 3-64-128-256, max-pool, 256 → 64
  int64_t code_groups = 4;       // feature = code_groups sub-vectors of encoder.out / code_groups
  int64_t codebook_size = 1024;  // one codebook shared by every group
  int64_t points_per_patch = 40;
  std::vector<int64_t> decoder{256, 256};  // hidden widths of the per-patch decoder MLP
  float commitment = 0.25f;                // β in ‖sg(q) − z‖²·β
  uint64_t seed = 1;                       // parameter initialisation

  int64_t feature_dim() const { return encoder.out; }
  int64_t code_dim() const { return encoder.out / code_groups; }
  int64_t patches() const { return encoder.centres; }
  void validate() const;  // throws std::invalid_argument naming the bad field
  double weight_count() const;  // weights of the layers and the codebook (no biases): a lower bound of the parameters
  std::string to_json() const;
  // Parses to_json() text; throws InputError naming `where` on malformed or invalid configs.
  static VqVaeConfig from_json(const std::string& text, const std::string& where);
};

// The frozen encoder's output for one object.
struct ObjectCode {
  Index codes;      // [M, G] codebook rows
  Tensor features;  // [M, F] quantised patch features (the codebook rows, concatenated per patch)
  Tensor centres;   // [M, 3] patch centres in the normalised frame
  std::array<float, 3> origin{};  // object centroid (input frame)
  float scale = 1;                // normalisation scale (input units per normalised unit)
  // O for the denoiser: [M, F + 3 + 1] = features | centres | scale.
  Tensor conditioning() const;
};

struct VqLoss {
  Var total;       // chamfer + codebook + commitment·β
  Var chamfer;     // mean over the batch
  Var codebook;    // ‖q − sg(z)‖² (mean)
  Var commitment;  // ‖z − sg(q)‖² (mean, before β)
  Index codes;     // [B, M, G]
  Tensor latents;  // [B·M·G, D] encoder sub-vectors (for dead-code restarts)
  Tensor reconstruction;  // [B, M·P, 3]
};

class VqVae : public Module {
 public:
  explicit VqVae(const VqVaeConfig& cfg);
  const VqVaeConfig& config() const { return cfg_; }

  // Canonical order + normalisation of one raw cloud [N, 3] (what encode() applies).
  static NormalizedCloud prepare(const Tensor& points);

  // Training graph on normalised clouds [B, N, 3].
  VqLoss forward_loss(const Tensor& points) const;
  // No-grad inference on a raw cloud [N, 3] (any frame and scale; N ≥ centres and group size).
  // The result depends only on the point set, not on its order.
  ObjectCode encode(const Tensor& points) const;
  // Decoded points [M·P, 3] in the normalised frame.
  Tensor decode(const ObjectCode& code) const;
  // encode + decode, mapped back into the input frame.
  Tensor reconstruct(const Tensor& points) const;

  // Replaces codebook rows whose count is 0 by random rows of `latents` [n, D]; returns how many.
  int64_t restart_dead_codes(const Tensor& latents, const std::vector<int64_t>& counts, Rng& rng);

  Var codebook;  // [K, D]

 private:
  Var decode_graph(const Var& zq, const Tensor& centres) const;  // zq [B, M, F], centres [B, M, 3]

  VqVaeConfig cfg_;
  Rng init_rng_;
  SetAbstraction encoder_;
  MLP decoder_;
};

// Mean Chamfer (normalised frame) between each cloud and reconstruct(), no augmentation, no grad.
double evaluate_chamfer(const VqVae& model, const std::vector<Tensor>& clouds);

}  // namespace funco::nn
