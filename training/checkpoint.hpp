#pragma once
// Versioned binary checkpoints (model + optimiser state).
//
// Layout (little-endian):
//   "FUNCOCKP" | u32 version | u32 0 | u64 config length | config (JSON text)
//   | u64 tensor count | per tensor: u64 name length, name, u32 ndim, i64 dims[ndim], u64 data offset
//   | u64 data bytes | float32 data (tensors back to back, in table order)
//   | u64 hash64 of every byte before it
// Written with write_file_atomic; every load error (missing, truncated, altered, wrong version,
// mismatched tensor) is an InputError (CorruptCache for damaged files) whose message starts with the path.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "models/nn/modules.hpp"
#include "training/optim.hpp"

namespace funco::nn {

inline constexpr uint32_t kCheckpointVersion = 1;

struct Checkpoint {
  std::string config;  // JSON text describing the model (free-form for the caller)
  std::vector<std::pair<std::string, Tensor>> tensors;
  const Tensor* find(const std::string& name) const;
};

void save_checkpoint(const std::filesystem::path& path, const Checkpoint& ck);
Checkpoint load_checkpoint(const std::filesystem::path& path);

// Model parameters become "model.<name>", optimiser state "optim.<entry>".
void save_training_state(const std::filesystem::path& path, const std::string& config, const Module& model,
                         const Adam* optim = nullptr);
// Copies the stored parameters into `model` (every parameter must be present with its shape); prefix "ema."
// loads a weight average saved with save_weight_average instead.
void load_model(const Checkpoint& ck, const Module& model, const std::string& where, const std::string& prefix = "model.");
void load_optimizer(const Checkpoint& ck, Adam& optim, const std::string& where);
// A WeightEma as "ema.<param>" tensors plus an "ema_steps" scalar; has_weight_average tells whether a file holds one.
void save_weight_average(Checkpoint& ck, const WeightEma& ema);
bool has_weight_average(const Checkpoint& ck);
void load_weight_average(const Checkpoint& ck, WeightEma& ema, const std::string& where);

}  // namespace funco::nn
