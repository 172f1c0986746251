// `funco train`: trains the FunCo model on a grasp file (resumable run directory), or exports a run's checkpoint.
#include <cmath>
#include <sstream>

#include "datasets/grasps/text_io.hpp"
#include "models/funco/checkpoint.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/dist/distributed.hpp"
#include "stages/train.hpp"

namespace funco::cli {
namespace {

Registrar train_cmd("train", "train the FunCo model: --config cpu|paper|tiny|FILE --grasps F --out DIR (resumes DIR/last.ckpt)",
                    [](CLI::App& sub, Globals& g) {
  static TrainOptions o;
  static std::string config = "cpu", grasps, out, vqvae, init;
  static int64_t epochs = -1, batch = -1, steps = 0;
  static float lr = -1;
  sub.add_option("--config", config, "model config: paper | cpu | tiny | path to a JSON file (configs/)");
  sub.add_option("--grasps", grasps, "training grasp file (.csv, .jsonl, .fgs, .pt)");
  sub.add_option("--out", out, "run directory (last.ckpt, loss.csv, loss.png); an existing last.ckpt is resumed");
  sub.add_option("--epochs", epochs, "override the config's epoch count")->check(CLI::Range(int64_t(1), int64_t(100000)));
  sub.add_option("--lr", lr, "override the config's learning rate")->check(CLI::Range(1e-12f, 10.0f));
  sub.add_option("--batch", batch, "override the config's batch (grasps per step, at most 65536 as in the config)")->check(CLI::Range(int64_t(1), int64_t(65536)));
  sub.add_option("--steps-per-epoch", steps, "steps per epoch (default: train grasps / batch)")->check(CLI::Range(int64_t(0), int64_t(10000000)));
  sub.add_option("--vqvae", vqvae, "frozen VQ-VAE checkpoint (default: the committed models/checkpoints/vqvae.ckpt, else an untrained, seeded encoder)");
  sub.add_option("--init", init, "warm start a new --out from this checkpoint's weights (same architecture; fresh optimiser "
                                 "and epochs; lr and loss weights from --config/--lr), e.g. models/checkpoints/funco_cpu.ckpt on a larger grasp set");
  static std::vector<std::string> val_objects;
  sub.add_option("--val-objects", val_objects, "grasps on these objects are validation grasps too (besides the split's "
                                               "held-out objects), e.g. shape+box")->delimiter(',');
  static bool keep_epochs = false;
  static bool no_fpa = false, no_cfa = false;
  sub.add_flag("--no-fpa", no_fpa, "ablation: train on hands without functional part alignment (one node per link, generic "
                                   "labels; `funco hands --no-fpa`); the checkpoint records it and generate follows it");
  sub.add_flag("--no-cfa", no_cfa, "ablation: train on hands without canonical frame alignment (native URDF link axes)");
  sub.add_flag("--keep-epochs", keep_epochs, "also write DIR/epoch_NNN.ckpt (weights only; with `ema` also the average, epoch_NNN.ema.ckpt) after each epoch, e.g. for --average");
  static std::string export_to;
  sub.add_option("--export", export_to, "instead of training: write --out DIR's last.ckpt without optimiser state to FILE "
                                         "(its weight average when the config has `ema`)");
  static std::vector<std::string> average;
  sub.add_option("--average", average, "with --export: write the mean weights of these checkpoints (one run's epochs) instead")
      ->delimiter(',');
  sub.callback([&g] {
    if (!average.empty() && export_to.empty()) throw InputError("--average: give the output file with --export FILE");
    if (!export_to.empty()) {
      if (dist::size() > 1) throw InputError("--export: runs in one process (without mpirun)");
      if (out.empty() && average.empty()) throw InputError("--export: give the run directory with --out DIR");
      const std::filesystem::path last = std::filesystem::path(out) / "last.ckpt";
      auto ck = average.empty() ? model::load_funco_checkpoint(last) : model::average_funco_checkpoints({average.begin(), average.end()});
      if (average.empty() && nn::has_weight_average(ck.raw)) {
        model::use_weight_average(ck, last.string());
        ck.meta["weights"] = "ema";
      }
      model::save_funco_checkpoint(export_to, *ck.model, *ck.vqvae, nullptr, ck.meta, nullptr, ck.representation);
      emit(g, {{"exported", export_to}, {"bytes", std::filesystem::file_size(export_to)}}, "wrote " + export_to + "\n");
      return;
    }
    if (grasps.empty() || out.empty()) throw InputError("train: give --grasps FILE and --out DIR");
    o.config = config, o.grasps = grasps, o.out = out, o.vqvae = vqvae, o.init = init, o.jobs = g.jobs, o.steps_per_epoch = steps;
    o.keep_epochs = keep_epochs, o.val_objects = val_objects;
    o.representation = {.fpa = !no_fpa, .cfa = !no_cfa};
    if (epochs >= 0) o.epochs = epochs;
    if (lr > 0) o.lr = lr;
    if (batch > 0) o.batch = batch;
    TrainResult r = run_train_stage(g.cache_dir(), g.optional_data_dir(), o);
    std::ostringstream text;
    text << "config " << r.config.name << " (" << r.parameters << " parameters), " << r.train_grasps << " train / "
         << r.val_grasps << " validation grasps";
    if (r.representation != model::Representation{}) text << ", hands " << r.representation.describe();
    if (r.start_epoch > 0) text << ", resumed at epoch " << r.start_epoch;
    text << "\n";
    if (!r.history.empty()) {
      const EpochLog& e = r.history.back();
      text << "epoch " << e.epoch << ": loss " << e.loss << ", validation " << e.val_loss;
      if (std::isfinite(e.val_loss_ema)) text << " (weight average " << e.val_loss_ema << ")";
      text << "\n";
    }
    text << "checkpoint: " << r.checkpoint.string() << "\n";
    emit(g, r.to_json(), text.str());
  });
});

}  // namespace
}  // namespace funco::cli
