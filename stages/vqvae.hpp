#pragma once
// `vqvae` stage (docs/design.md §10): pre-trains the object VQ-VAE on the surface samples of the train objects that are
// present, with augmentation, then it is frozen. Cached: the checkpoint plus a JSON report (reconstruction
// Chamfer on train and held-out objects, codebook usage). The committed copy lives at default_vqvae_checkpoint().
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "training/vqvae_training.hpp"

namespace funco {

struct VqStageOptions {
  nn::VqVaeConfig config;
  nn::VqTrainOptions train;
  int64_t epochs = 60;
  int64_t copies = 8;             // clouds per object per epoch (each an independent random 512-point subset)
  int64_t points_per_cloud = 8192;  // of the 65,536 cached samples, an even stride
  uint64_t seed = 1;
};

struct VqStageResult {
  std::filesystem::path checkpoint;
  nlohmann::json report;  // epochs, steps, train/validate Chamfer, codes_used, perplexity, per-epoch history
  bool rebuilt = false;
};

// The repository's frozen object encoder (models/checkpoints/vqvae.ckpt, reproduced by `make vqvae`).
std::filesystem::path default_vqvae_checkpoint();

VqStageResult run_vqvae_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                              const VqStageOptions& opt, bool force = false);

// The object's cloud as the encoder sees it: the even-stride subset of its cached surface samples.
nn::Tensor object_cloud(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                        const std::string& object, int64_t points = 8192);

}  // namespace funco
