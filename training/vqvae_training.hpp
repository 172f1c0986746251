#pragma once
// Training and persistence of the VQ-VAE object encoder (models/nn/vqvae.hpp): Adam with augmentation, and its
// checkpoint (training/checkpoint.hpp: the config as JSON, the weights, optimiser state when given).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "models/nn/vqvae.hpp"
#include "training/checkpoint.hpp"
#include "training/optim.hpp"

namespace funco::nn {

struct VqTrainOptions {
  int64_t batch = 16;
  float lr = 1e-3f;
  float clip = 1.f;             // global gradient-norm clip
  int64_t restart_every = 100;  // steps between dead-code restarts (0 = never); codes are also data-initialised at step 0
  bool rotate_z = true;         // random rotation about z
  float scale_jitter = 0.1f;    // per-axis scale factor in [1 − s, 1 + s]
  float point_jitter = 0.005f;  // Gaussian noise σ on the normalised points
};

struct VqEpochStats {
  int64_t epoch = 0, steps = 0;  // steps so far
  double chamfer = 0;            // mean training reconstruction Chamfer this epoch (augmented inputs)
  double codebook_loss = 0, commitment_loss = 0;
  int64_t codes_used = 0;        // distinct codebook rows assigned this epoch
  double perplexity = 0;         // exp(entropy) of the code histogram this epoch
  int64_t restarted = 0;         // dead codes re-seeded this epoch
  double seconds = 0;
};

using VqProgress = std::function<void(const VqEpochStats&)>;

// Adam training with augmentation (rotation about z, anisotropic scaling, jitter, random subset of
// num_points). Deterministic for a seed (and any thread count). Clouds are raw [N_i, 3] sets.
std::vector<VqEpochStats> train_vqvae(VqVae& model, const std::vector<Tensor>& clouds, int64_t epochs, uint64_t seed,
                                      const VqProgress& progress = {}, const VqTrainOptions& opt = {});
struct VqTrainResult {
  std::unique_ptr<VqVae> model;
  std::vector<VqEpochStats> history;
};
VqTrainResult train_vqvae(const std::vector<Tensor>& clouds, const VqVaeConfig& cfg, int64_t epochs, uint64_t seed,
                          const VqProgress& progress = {}, const VqTrainOptions& opt = {});

void save_vqvae(const std::filesystem::path& path, const VqVae& model, const Adam* optim = nullptr);
// InputError naming the file for a missing, damaged or mismatched checkpoint.
std::unique_ptr<VqVae> load_vqvae(const std::filesystem::path& path);
// InputError naming `where` when ck's tensors under `prefix` hold fewer weights than cfg asks for: called before the
// model is built, since a config may claim up to 2e9 parameters the file does not have.
void check_vqvae_weights(const VqVaeConfig& cfg, const Checkpoint& ck, const std::string& prefix, const std::string& where);

}  // namespace funco::nn
