#pragma once
// Diffusion on the grasp state (docs/design.md §10): linear β schedule over T steps, the training loss
// L = L_d + E[ᾱ_t² (λ_p L_p + λ_c L_c)] and the stochastic DDIM sampler.
#include <array>
#include <vector>

#include "models/funco/model.hpp"
#include "models/hand/targets.hpp"
#include "models/nn/ops_sdf.hpp"

namespace funco::model {

struct Schedule {
  explicit Schedule(const FuncoConfig& cfg);
  std::vector<double> beta, alpha_bar;  // index t = 0 … T−1
  int64_t T() const { return int64_t(beta.size()); }
};

// One object as the model and the losses see it.
struct ObjectInput {
  Tensor conditioning;  // [M, object_dim] O
  Tensor centres;       // [M, 3] patch centres in the object frame (m)
  float scale = 1;      // object scale (m)
  nn::SdfView sdf;      // signed distance grid (object frame, m)
};

// One training row: a grasp's x0 against reference k, at timestep t.
struct LossRow {
  int hand = 0, object = 0, reference = 0;
  int64_t t = 0;
  std::array<float, kSlots * kStateDim> x0{};
};

struct LossTerms {
  Var total;
  Var wrist_t, wrist_r, other_t, other_r;  // the four L_d blocks
  Var penetration, contact;                // mean over rows of ᾱ_t²·L_p and ᾱ_t²·L_c (before λ); undefined when λ = 0
};

RowSpec row_spec(const LossRow& r, const ObjectInput& o);

// The normalisers of a whole batch: each L_d block's mask count (valid slots × 3 channels) and the row count.
// A shard of the batch passed with the whole batch's LossScale gets a loss whose sum over the shards (and so the
// sum of their gradients) is the whole batch's loss (data-parallel training, docs/scaling.md).
struct LossScale {
  std::array<double, 4> count{};  // wrist t, wrist r, other t, other r
  int64_t rows = 0;
};
LossScale loss_scale(const std::vector<const HandInput*>& hands, const std::vector<LossRow>& rows);

// eps: [B, S, 6] standard normal noise (masked to valid channels inside). `whole`: normalise by a larger batch's
// counts instead of these rows' own (nullptr: these rows are the batch).
LossTerms diffusion_loss(const FuncoModel& model, const Schedule& sched, const std::vector<const HandInput*>& hands,
                         const std::vector<const ObjectInput*>& objects, const std::vector<LossRow>& rows,
                         const Tensor& eps, const LossScale* whole = nullptr);

// Which valid slots of x0 (per row) are contact parts: some region point within cfg.contact_threshold of the
// surface. [B, S] of 0/1.
Tensor contact_parts(const FuncoModel& model, const std::vector<const HandInput*>& hands,
                     const std::vector<const ObjectInput*>& objects, const std::vector<LossRow>& rows);

// Descending DDIM timesteps: (i + 1)·T/steps − 1 for i = steps−1 … 0 (starts at T − 1).
std::vector<int64_t> ddim_timesteps(int64_t T, int64_t steps);

// The sampler's settings for one call; a negative field takes the model config's (the paper's 20 steps, η = 1,
// injected noise ×0.2).
struct SamplingOverrides {
  int64_t steps = -1;
  float eta = -1.f;
  float noise_scale = -1.f;
};

// Stochastic DDIM from x_T ~ N(0, I) on valid channels; returns x0 [B, S, 6]. σ_t = η·sqrt((1−ᾱ')/(1−ᾱ))·
// sqrt(1−ᾱ/ᾱ'); x' = sqrt(ᾱ')·x̂0 + sqrt(1−ᾱ'−σ²)·ε̂ + noise_scale·σ·z.
Tensor ddim_sample(const FuncoModel& model, const Schedule& sched, const Conditioning& cond, nn::Rng& rng,
                   const SamplingOverrides& sampling = {});

}  // namespace funco::model
