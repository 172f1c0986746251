// `funco vqvae`: pre-train the frozen object VQ-VAE on the train objects (cached stage); --install copies the
// result to the repository's committed checkpoint (models/checkpoints/vqvae.ckpt + vqvae.json).
#include <cstdio>
#include <sstream>

#include "pipeline/cli/command.hpp"
#include "pipeline/core/io.hpp"
#include "stages/vqvae.hpp"

namespace funco::cli {
namespace {

Registrar vqvae_cmd("vqvae", "pre-train the object VQ-VAE on the train objects (docs/design.md §10)", [](CLI::App& sub, Globals& g) {
  static VqStageOptions opt;
  static bool force = false, install = false;
  sub.add_option("--epochs", opt.epochs, "training epochs (each: every train object x --copies)")->check(CLI::Range(int64_t(1), int64_t(100000)));
  sub.add_option("--copies", opt.copies, "random 512-point clouds per object per epoch")->check(CLI::Range(int64_t(1), int64_t(10000)));
  sub.add_option("--seed", opt.seed, "training seed")->check(CLI::NonNegativeNumber);
  sub.add_option("--lr", opt.train.lr, "Adam learning rate")->check(CLI::Range(1e-12f, 10.0f));
  sub.add_flag("--force", force, "retrain even when the cache is fresh");
  sub.add_flag("--install", install, "copy the checkpoint and report to models/checkpoints/");
  sub.callback([&g] {
    VqStageResult r = run_vqvae_stage(g.cache_dir(), g.data_dir(), opt, force);
    nlohmann::json out = r.report;
    out.erase("history");
    out["checkpoint"] = r.checkpoint.string();
    out["rebuilt"] = r.rebuilt;
    if (install) {
      const auto dst = default_vqvae_checkpoint();
      std::filesystem::create_directories(dst.parent_path());
      write_file_atomic(dst, read_file(r.checkpoint));
      auto rep = dst;
      write_file_atomic(rep.replace_extension(".json"), r.report.dump(1));
      out["installed"] = dst.string();
    }
    std::ostringstream t;
    t << "vqvae: " << out["train_objects"] << " train objects, " << out["steps"] << " steps, train Chamfer "
      << out["train_chamfer"] << ", held-out Chamfer " << out["validate_chamfer"] << ", codes used by the objects "
      << out["codes_used_by_objects"] << " of " << opt.config.codebook_size << (r.rebuilt ? "" : " (cached)") << "\n";
    emit(g, out, t.str());
  });
});

}  // namespace
}  // namespace funco::cli
