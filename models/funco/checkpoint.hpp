#pragma once
// A FunCo checkpoint holds everything generation needs: the model config, the model weights and the frozen
// VQ-VAE (config + weights, embedded), plus optionally the Adam state and free-form training metadata
// (epoch, loss history) for resuming. Format: training/checkpoint.hpp (version 1) with tensors "model.*",
// "vqvae.*", "optim.*", "ema.*" (a weight average) and the config text {"funco": …, "vqvae": …, "representation": …,
// "meta": …}.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/funco/model.hpp"
#include "models/hand/functional.hpp"
#include "models/nn/vqvae.hpp"
#include "training/checkpoint.hpp"

namespace funco::model {

// The hand representation a model was trained on (docs/model.md, "Ablations"): whether its hand tensors had
// functional part alignment (fpa) and canonical frame alignment (cfa), both on in FunCo. A model only makes sense
// on hands built the same way, so the checkpoint records it ("representation": {"fpa": …, "cfa": …}); a checkpoint
// written before the ablations has no such field and is fpa = cfa = on.
struct Representation {
  bool fpa = true, cfa = true;
  bool operator==(const Representation&) const = default;
  FunctionalOptions options() const;  // the hands stage's options for it
  std::string describe() const;       // "fpa=off, cfa=on"
  std::string flags() const;          // the command-line flags that ask for it ("--no-fpa --no-cfa"; "" for the default)
};
// InputError naming the checkpoint when `asked` (by the command's --no-fpa/--no-cfa, or their absence) is not the
// representation `trained` of checkpoint `ckpt`; `advice` ends the message (what to do instead).
void require_representation(const std::filesystem::path& ckpt, const Representation& trained, const Representation& asked,
                            const std::string& advice);

void save_funco_checkpoint(const std::filesystem::path& path, const FuncoModel& model, const nn::VqVae& vqvae,
                           const nn::Adam* optim = nullptr, const nlohmann::json& meta = nlohmann::json::object(),
                           const nn::WeightEma* ema = nullptr, const Representation& representation = {});

struct LoadedFunco {
  FuncoConfig config;
  std::unique_ptr<FuncoModel> model;
  std::unique_ptr<nn::VqVae> vqvae;
  Representation representation;
  nlohmann::json meta;
  nn::Checkpoint raw;  // for load_optimizer
};
// InputError / CorruptCache naming the file on any problem (missing, truncated, not a FunCo checkpoint, shapes).
LoadedFunco load_funco_checkpoint(const std::filesystem::path& path);
// Replaces the loaded weights with the checkpoint's weight average (a run trained with `ema`); InputError when it has none.
void use_weight_average(LoadedFunco& ck, const std::string& where);

// The element-wise mean of the weights of checkpoints of one run (e.g. its last few epochs): one model whose
// success varies less from epoch to epoch than any single one. They must share the architecture, the noise
// schedule, the embedded VQ-VAE and the representation (InputError naming the file otherwise); config, VQ-VAE and
// representation are the first's, the meta records the sources under "averaged".
LoadedFunco average_funco_checkpoints(const std::vector<std::filesystem::path>& paths);

}  // namespace funco::model
