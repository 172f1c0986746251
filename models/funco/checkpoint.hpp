#pragma once
// A FunCo checkpoint holds everything generation needs: the model config, the model weights and the frozen
// VQ-VAE (config + weights, embedded), plus optionally the Adam state and free-form training metadata
// (epoch, loss history) for resuming. Format: training/checkpoint.hpp (version 1) with tensors "model.*",
// "vqvae.*", "optim.*", "ema.*" (a weight average) and the config text {"funco": …, "vqvae": …, "meta": …}.
#include <filesystem>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/funco/model.hpp"
#include "models/nn/vqvae.hpp"
#include "training/checkpoint.hpp"

namespace funco::model {

void save_funco_checkpoint(const std::filesystem::path& path, const FuncoModel& model, const nn::VqVae& vqvae,
                           const nn::Adam* optim = nullptr, const nlohmann::json& meta = nlohmann::json::object(),
                           const nn::WeightEma* ema = nullptr);

struct LoadedFunco {
  FuncoConfig config;
  std::unique_ptr<FuncoModel> model;
  std::unique_ptr<nn::VqVae> vqvae;
  nlohmann::json meta;
  nn::Checkpoint raw;  // for load_optimizer
};
// InputError / CorruptCache naming the file on any problem (missing, truncated, not a FunCo checkpoint, shapes).
LoadedFunco load_funco_checkpoint(const std::filesystem::path& path);
// Replaces the loaded weights with the checkpoint's weight average (a run trained with `ema`); InputError when it has none.
void use_weight_average(LoadedFunco& ck, const std::string& where);

// The element-wise mean of the weights of checkpoints of one run (e.g. its last few epochs): one model whose
// success varies less from epoch to epoch than any single one. They must share the architecture, the noise
// schedule and the embedded VQ-VAE (InputError naming the file otherwise); config and VQ-VAE are the first's, the
// meta records the sources under "averaged".
LoadedFunco average_funco_checkpoints(const std::vector<std::filesystem::path>& paths);

}  // namespace funco::model
