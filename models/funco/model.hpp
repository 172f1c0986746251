#pragma once
// The FunCo-Grasp network (docs/design.md §10): MAF graph encoder (node branch: PointNet on each part cloud + region
// mask fused with the URDF attributes and labels, message passing over the hand graph → N; edge branch:
// relative reference poses + hop distances → E) and the relation-aware graph denoiser (timestep embedding;
// units of ON cross-attention + FFN and NN self-attention + FFN whose relation states are recomputed from the current
// x_t composed with R and the wrist pose; predicts ε ∈ R^{25×6}).
//
// Shapes: S = 25 slots, B batch rows, M object patches, D node width, Dr relation width.
// Geometry conventions (models/hand/targets.hpp): x[:, 0] is the wrist part's pose in the object frame,
// translation / object scale; x[:, s>0] are residuals from the reference pose R_s in the wrist-relative,
// mirrored (left-hand) frame: t = R_s.t + scale·x.t, Rot = R_s.R·exp(x.ω).
#include <memory>
#include <string>
#include <vector>

#include "models/funco/config.hpp"
#include "models/hand/hand_tensors.hpp"
#include "models/nn/modules.hpp"

namespace funco::model {

using nn::Index;
using nn::Tensor;
using nn::Var;

// Per-hand constant inputs of the model, built once from the hand tensors.
struct HandInput {
  std::string hand;
  bool right_handed = true;
  int references = 0;    // K
  Tensor cloud;          // [S, P, 4]: part-frame points / length_unit + region mask
  Tensor valid;          // [S]
  Tensor adjacency;      // [S, S]: row-normalised, both directions along the kinematic tree
  Tensor hops;           // [S, S, max_hops + 2] one-hot hop bucket (last = unreachable / absent)
  Tensor attributes;     // [S, 27]
  Tensor ref;            // [K, S, 6] reference poses (wrist-relative, mirrored)
  Tensor surface;        // [S, Q, 3] loss points on each part (m, part frame, mirrored)
  Tensor surface_w;      // [S, Q] area weights (1/Q on valid slots)
  Tensor region;         // [S, Q, 3] contact-region points (m, part frame, mirrored)
  Tensor region_w;       // [S, Q] region weights, summing to 1 per valid slot
};
HandInput make_hand_input(const HandTensors& t, const FuncoConfig& cfg);

// Everything the denoiser is conditioned on for B rows (fixed over one sampling run).
struct Conditioning {
  Var nodes;        // [B, S, D] N
  Var edges;        // [B, S, S, Dr] E
  Var objects;      // [B, M, D] object tokens from O
  Tensor centres;   // [B, M, 3] patch centres in the object frame (m)
  Tensor ref;       // [B, S, 6]
  Tensor valid;     // [B, S]
  Tensor scale;     // [B] object scale (m)
  Tensor mirror;    // [B] -1 for right hands (lateral flip between mirrored and true wrist frames), +1 for left
  // Per denoiser unit, what does not depend on x_t: the ON keys and values of the object tokens and the projected
  // edge features. Computed once by condition(), reused by every DDIM step.
  struct Unit {
    Var on_k, on_v;   // [B, H, M, D/H]
    Var edge;         // [B, S, S, Dr]
  };
  std::vector<Unit> units;
  int64_t rows() const { return valid.size(0); }
};

// Per-row inputs for conditioning: which hand, which reference configuration, which object.
struct RowSpec {
  int hand = 0;          // index into the hands passed to condition()
  int reference = 0;     // k
  Tensor object;         // [M, object_dim] O (VQ-VAE conditioning)
  Tensor centres;        // [M, 3] patch centres in the object frame (m)
  float scale = 1;       // object scale (m)
};

// Part poses composed from a state x (differentiable in x).
struct PartPoses {
  Var Rw, tw;      // [B, 3, 3], [B, 3]: wrist part in the object frame (m)
  Var Rrel, trel;  // [B, S, 3, 3], [B, S, 3]: parts in the mirrored wrist frame (m); slot 0 = identity
};
PartPoses compose_poses(const Var& x, const Tensor& ref, const Tensor& scale);
// Part-frame points [B, S, Q, 3] (mirrored) → object-frame points [B, S·Q, 3].
Var parts_to_object(const PartPoses& p, const Var& local, const Tensor& mirror);

struct Unit;

class FuncoModel : public nn::Module {
 public:
  explicit FuncoModel(const FuncoConfig& cfg);
  ~FuncoModel() override;
  const FuncoConfig& config() const { return cfg_; }

  // Node features N for each hand → [H, S, D].
  Var encode_nodes(const std::vector<const HandInput*>& hands) const;
  // Edge features E from reference poses [B, S, 6] and hop one-hots [B, S, S, max_hops + 2] → [B, S, S, Dr].
  Var encode_edges(const Tensor& ref, const Tensor& hops) const;
  // Object tokens from O [B, M, object_dim] → [B, M, D].
  Var encode_objects(const Tensor& objects) const;
  Conditioning condition(const std::vector<const HandInput*>& hands, const std::vector<RowSpec>& rows) const;

  // ε̂ [B, S, 6] for x_t [B, S, 6] at integer timesteps t (one per row); zero on invalid slots.
  Var denoise(const Var& x_t, const std::vector<int64_t>& t, const Conditioning& c) const;

  // Public so the gradient test can substitute parameters.
  std::unique_ptr<nn::Linear> x_embed, head;

 private:
  Var time_embedding(const std::vector<int64_t>& t) const;

  FuncoConfig cfg_;
  nn::Rng init_rng_;
  std::vector<std::unique_ptr<nn::Linear>> pointnet_;
  std::unique_ptr<nn::MLP> node_fuse_, edge_mlp_, object_mlp_, time_mlp_;
  std::vector<std::unique_ptr<nn::MLP>> message_;
  std::vector<std::unique_ptr<nn::LayerNorm>> message_norm_;
  std::vector<std::unique_ptr<Unit>> units_;
  std::unique_ptr<nn::LayerNorm> out_norm_;
};

// Width of the ON / NN geometric relation features.
constexpr int64_t kOnGeom = 13, kNnGeom = 13;

}  // namespace funco::model
