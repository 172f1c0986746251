#pragma once
// Optimisers for the autograd engine: Adam / AdamW, a step learning-rate schedule, global-norm
// gradient clipping and the process-wide deterministic seed.
#include <string>
#include <utility>
#include <vector>

#include "models/nn/modules.hpp"

namespace funco::nn {

// Process-wide generator for code that does not thread its own Rng; manual_seed makes runs repeatable.
Rng& global_rng();
void manual_seed(uint64_t seed);

struct AdamOptions {
  float lr = 1e-3f;
  float beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  float weight_decay = 0.f;
  bool decoupled = false;  // true = AdamW (decay applied to the weights, not the gradient)
};

class Adam {
 public:
  Adam(NamedParams params, AdamOptions opt = {});
  void step();       // parameters without a gradient are skipped
  void zero_grad();  // clears every parameter's gradient
  float lr() const { return opt_.lr; }
  void set_lr(float lr) { opt_.lr = lr; }
  int64_t steps() const { return t_; }
  const AdamOptions& options() const { return opt_; }
  const NamedParams& params() const { return params_; }

  // Moment estimates as named tensors ("m.<param>", "v.<param>") plus "step" and "lr" scalars.
  std::vector<std::pair<std::string, Tensor>> state() const;
  // Restores state(); throws InputError naming `where` on missing/mis-shaped entries.
  void load_state(const std::vector<std::pair<std::string, Tensor>>& state, const std::string& where);

 private:
  NamedParams params_;
  AdamOptions opt_;
  std::vector<Tensor> m_, v_;
  int64_t t_ = 0;
};

// lr = base · gamma^floor(epoch / step_size); call step() once per epoch.
class StepLR {
 public:
  StepLR(Adam& opt, int64_t step_size, float gamma);
  void step();
  int64_t epoch() const { return epoch_; }
  void set_epoch(int64_t e);

 private:
  Adam& opt_;
  int64_t step_size_;
  float gamma_, base_;
  int64_t epoch_ = 0;
};

// Exponential moving average of a model's weights (Polyak averaging), the weights to evaluate and export:
// after every optimiser step shadow ← d·shadow + (1 − d)·w with d = min(decay, (1 + t) / (10 + t)), so the
// first steps do not keep the random initialisation. Stored as the shadows by parameter name plus the step count.
class WeightEma {
 public:
  WeightEma(NamedParams params, float decay);  // the shadows start as copies of the weights
  void update();
  void swap_with_weights();  // the model then holds the averages; call again to restore
  int64_t steps() const { return t_; }
  const NamedParams& params() const { return params_; }
  const std::vector<Tensor>& shadows() const { return shadow_; }
  // Restores shadows (same order and shapes as params()) and the step count; throws InputError naming `where`.
  void load(std::vector<Tensor> shadows, int64_t steps, const std::string& where);

 private:
  NamedParams params_;
  float decay_;
  std::vector<Tensor> shadow_;
  int64_t t_ = 0;
};

// Data-parallel training (docs/scaling.md): every parameter's gradient (zeros where it has none), then one flag
// per parameter (1 where it has a gradient), then `extra` values: the one flat buffer an allreduce sums over ranks.
std::vector<float> pack_gradients(const NamedParams& params, const std::vector<float>& extra = {});
// The summed buffer back into the gradients: a parameter gets its summed gradient where some rank had one (flag
// sum > 0) and stays without one (Adam skips it, as in one process) where none had. Returns the `extra` values.
// std::invalid_argument when the buffer's length does not fit the parameters.
std::vector<float> unpack_gradients(const NamedParams& params, const std::vector<float>& buf, size_t extra);

// Scales all gradients so their joint L2 norm is at most max_norm; returns the norm before clipping.
float clip_grad_norm(const std::vector<Var>& params, float max_norm);

}  // namespace funco::nn
