// The train stage without the data folder: the tiny config on parametric-hand grasps around the analytic demo
// objects; resuming refuses another grasp file, --init warm-starts a new run from a checkpoint's weights, and
// --keep-epochs keeps each epoch's weights.
#include <gtest/gtest.h>

#include <random>

#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "models/funco/checkpoint.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/train.hpp"
#include "tests/support/support.hpp"

using namespace funco;

namespace {

void write_parametric_grasps(const fs::path& file, int n, uint64_t seed) {
  LoadedHand h = load_hand({}, "parametric");
  std::mt19937_64 rng(seed);
  std::vector<grasps::GraspRecord> out;
  for (int i = 0; i < n; ++i) {
    grasps::GraspRecord r;
    r.hand = "parametric";
    r.object = i % 2 ? "shape+box" : "shape+sphere";
    r.T_w.translation() = Eigen::Vector3d(0.01 * (i % 3), 0, -0.09);
    r.q = sample_reference_config(h.model, rng);
    out.push_back(r);
  }
  grasps::write_grasps(file, out);
}

// Largest absolute difference between two checkpoints' model weights.
double weight_distance(const fs::path& a, const fs::path& b) {
  auto A = model::load_funco_checkpoint(a), B = model::load_funco_checkpoint(b);
  auto pa = A.model->named_parameters(), pb = B.model->named_parameters();
  double d = 0;
  for (size_t i = 0; i < pa.size(); ++i)
    for (int64_t j = 0; j < pa[i].second.numel(); ++j)
      d = std::max(d, double(std::abs(pa[i].second.value().data()[j] - pb[i].second.value().data()[j])));
  return d;
}

}  // namespace

TEST(TrainStage, ResumeRefusesAnotherGraspFileAndInitWarmStarts) {
  fs::path dir = make_temp_dir("train_stage");
  write_parametric_grasps(dir / "a.csv", 6, 1);
  write_parametric_grasps(dir / "b.csv", 8, 2);
  TrainOptions o;
  o.config = "tiny", o.grasps = dir / "a.csv", o.out = dir / "run_a", o.epochs = 1, o.steps_per_epoch = 40, o.jobs = 1;
  o.keep_epochs = true;
  TrainResult a = run_train_stage(dir / "cache", {}, o);  // 40 steps: far from the (seeded) initial weights
  EXPECT_EQ(weight_distance(dir / "run_a" / "last.ckpt", dir / "run_a" / "epoch_001.ckpt"), 0.0);  // --keep-epochs
  o.steps_per_epoch = 2, o.keep_epochs = false;
  ASSERT_EQ(a.history.size(), 1u);
  EXPECT_EQ(a.train_grasps, 6);
  EXPECT_TRUE(std::isfinite(a.history[0].loss));

  o.grasps = dir / "b.csv";  // same run directory, another grasp file
  try {
    run_train_stage(dir / "cache", {}, o);
    FAIL() << "resumed on another grasp file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("another grasp file"), std::string::npos) << e.what();
  }

  o.out = dir / "run_b", o.init = dir / "run_a" / "last.ckpt", o.lr = 3e-4f;  // a warm start may change training fields
  TrainResult b = run_train_stage(dir / "cache", {}, o);
  EXPECT_FLOAT_EQ(model::load_funco_checkpoint(dir / "run_b" / "last.ckpt").config.lr, 3e-4f);
  EXPECT_EQ(b.start_epoch, 0);
  ASSERT_EQ(b.history.size(), 1u);
  EXPECT_EQ(b.train_grasps, 8);
  auto meta = model::load_funco_checkpoint(dir / "run_b" / "last.ckpt").meta;
  EXPECT_EQ(meta.at("init").at("checkpoint"), (dir / "run_a" / "last.ckpt").string());
  EXPECT_EQ(meta.at("init").at("epochs"), 1);

  o.out = dir / "run_c", o.init.clear();  // the same 2 steps from the initial weights instead
  run_train_stage(dir / "cache", {}, o);
  const double warm = weight_distance(dir / "run_a" / "last.ckpt", dir / "run_b" / "last.ckpt");
  const double fresh = weight_distance(dir / "run_a" / "last.ckpt", dir / "run_c" / "last.ckpt");
  EXPECT_GT(fresh, 3 * warm) << "run b did not start from run a's weights";

  TrainOptions bad = o;
  bad.out = dir / "run_d", bad.init = dir / "run_a" / "last.ckpt", bad.config = "cpu";
  funco::test::expect_input_error([&] { run_train_stage(dir / "cache", {}, bad); }, {"last.ckpt", "another architecture", "node_dim"});
}

// A config with `ema`: each kept epoch also has the weight average, last.ckpt carries it (so export writes it and
// a resume continues it: 1 + 1 epochs give the same average as 2).
TEST(TrainStage, WeightAverageIsKeptExportedAndResumed) {
  fs::path dir = make_temp_dir("train_ema");
  write_parametric_grasps(dir / "a.csv", 6, 1);
  funco::write_file_atomic(dir / "ema.json", R"({"name": "tiny", "ema": 0.9})");
  TrainOptions o;
  o.config = (dir / "ema.json").string(), o.grasps = dir / "a.csv", o.out = dir / "straight", o.epochs = 2;
  o.steps_per_epoch = 6, o.jobs = 1, o.keep_epochs = true;
  TrainResult a = run_train_stage(dir / "cache", {}, o);
  ASSERT_EQ(a.history.size(), 2u);
  const fs::path run = dir / "straight";
  EXPECT_GT(weight_distance(run / "epoch_002.ckpt", run / "epoch_002.ema.ckpt"), 0.0);
  auto last = model::load_funco_checkpoint(run / "last.ckpt");
  EXPECT_FLOAT_EQ(last.config.ema, 0.9f);
  model::use_weight_average(last, "last.ckpt");
  model::save_funco_checkpoint(dir / "exported.ckpt", *last.model, *last.vqvae);
  EXPECT_EQ(weight_distance(dir / "exported.ckpt", run / "epoch_002.ema.ckpt"), 0.0);

  o.out = dir / "resumed", o.epochs = 1, o.keep_epochs = false;
  run_train_stage(dir / "cache", {}, o);
  o.epochs = 2;
  TrainResult b = run_train_stage(dir / "cache", {}, o);
  EXPECT_EQ(b.start_epoch, 1);
  auto resumed = model::load_funco_checkpoint(dir / "resumed" / "last.ckpt");
  model::use_weight_average(resumed, "last.ckpt");
  model::save_funco_checkpoint(dir / "resumed.ckpt", *resumed.model, *resumed.vqvae);
  EXPECT_EQ(weight_distance(dir / "exported.ckpt", dir / "resumed.ckpt"), 0.0);

  auto plain = model::load_funco_checkpoint(run / "epoch_001.ckpt");  // weights-only files hold no average
  funco::test::expect_input_error([&] { model::use_weight_average(plain, "epoch_001.ckpt"); }, {"epoch_001.ckpt", "no weight average"});
}
