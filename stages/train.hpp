#pragma once
// `train` stage (docs/design.md §10): grasp records → cached part-pose targets (run_targets_stage) → x0 against a
// random reference configuration per row; object conditioning from the frozen VQ-VAE (each object encoded
// once); 10 timesteps per grasp; balanced sampling over hands; Adam with a step schedule; validation loss on
// the grasps of held-out objects; resumable from DIR/last.ckpt (optimiser state included); loss.csv + loss.png.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/grasps/record.hpp"
#include "models/funco/checkpoint.hpp"
#include "models/funco/config.hpp"
#include "models/funco/diffusion.hpp"
#include "training/optim.hpp"

namespace funco {

struct TrainOptions {
  std::string config = "cpu";       // preset (paper, cpu, tiny) or JSON file
  std::filesystem::path grasps;     // grasp file (.csv, .jsonl, .fgs, .pt)
  std::filesystem::path out;        // run directory
  std::optional<int64_t> epochs;    // override the config's
  std::optional<float> lr;
  std::optional<int64_t> batch;
  std::filesystem::path vqvae;      // frozen VQ-VAE checkpoint; empty = default_vqvae_checkpoint() when present, else an untrained (seeded) one
  // Warm start for a new run directory: the model and VQ-VAE weights of this checkpoint (same config), a fresh
  // optimiser and epoch count (e.g. continue the committed checkpoint on a larger grasp set). Ignored when the
  // run directory already has a last.ckpt (that is resumed).
  std::filesystem::path init;
  // The hand representation (--no-fpa/--no-cfa ablations): the hand tensors and the grasps' part targets are built
  // with it and every checkpoint records it; a resume or warm start from a checkpoint with another is refused.
  model::Representation representation;
  int64_t max_val_rows = 320;       // validation rows (grasp × timestep), fixed noise
  int64_t steps_per_epoch = 0;      // 0: ceil(train grasps / batch)
  bool keep_epochs = false;         // also write DIR/epoch_NNN.ckpt (weights only; with `ema` also epoch_NNN.ema.ckpt) after each epoch
  std::vector<std::string> val_objects;  // grasps on these objects validate too (besides the split's held-out objects)
  int jobs = 0;  // engine threads per process; 0: all cores, divided by the ranks on this machine under mpirun
};

struct EpochLog {
  int64_t epoch = 0;
  double lr = 0, loss = 0, wrist_t = 0, wrist_r = 0, other_t = 0, other_r = 0, penetration = 0, contact = 0;
  double val_loss = NAN;  // L_d + geometric terms on held-out-object grasps (NaN when there are none)
  double val_loss_ema = NAN;  // the same on the weight average (NaN without `ema`)
  double seconds = 0, rows_per_second = 0;
  nlohmann::json to_json() const;
  static EpochLog from_json(const nlohmann::json& j);
};

struct TrainResult {
  std::filesystem::path checkpoint;
  model::FuncoConfig config;
  model::Representation representation;
  int64_t parameters = 0;
  int64_t train_grasps = 0, val_grasps = 0;
  int64_t start_epoch = 0;  // > 0 when resumed
  std::vector<EpochLog> history;
  nlohmann::json to_json() const;
};

// The loss terms of one step over the whole global batch.
struct StepLoss {
  double total = 0, wrist_t = 0, wrist_r = 0, other_t = 0, other_r = 0, penetration = 0, contact = 0;
};

// One optimiser step on a global batch: `rows` (`group` consecutive rows per grasp) and its noise eps [rows, S, 6].
// shards == 1: the whole batch in this process. shards > 1 (data-parallel, docs/scaling.md): this process, shard
// `shard`, takes its contiguous part of the grasps (dist::shard), normalised by the whole batch's counts
// (model::loss_scale), so the sum over the ranks of the gradients, taken with one allreduce over one flat buffer
// (nn::pack_gradients, the loss terms appended), is the whole batch's gradient; every rank then clips and applies
// the same Adam step and weight-average update.
StepLoss train_step(model::FuncoModel& net, const model::Schedule& sched, const std::vector<const model::HandInput*>& hands,
                    const std::vector<const model::ObjectInput*>& objects, const std::vector<model::LossRow>& rows,
                    const nn::Tensor& eps, int64_t group, nn::Adam& adam, float clip, nn::WeightEma* ema, int shard = 0,
                    int shards = 1);

// Under mpirun every rank runs this with the same options: rank 0 takes the run directory's lock, fills the caches
// first and alone writes the checkpoints, loss.csv and loss.png; the others read the caches after it.
TrainResult run_train_stage(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                            const TrainOptions& opt);

}  // namespace funco
