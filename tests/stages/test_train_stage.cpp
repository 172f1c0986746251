// The train stage without the data folder: the tiny config on parametric-hand grasps around the analytic demo
// objects; resuming refuses another grasp file, --init warm-starts a new run from a checkpoint's weights,
// --keep-epochs keeps each epoch's weights, and --no-fpa trains (and generates) on ablated hands.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <random>
#include <sstream>


#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "models/funco/checkpoint.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/generate.hpp"
#include "stages/targets.hpp"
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

// The --no-fpa ablation (docs/model.md, "Ablations"): a tiny run on no-fpa hands records the representation in every
// checkpoint; its hand tensors and part targets are cache items of their own beside the default run's; generation
// from it builds no-fpa hands (one node per link with geometry, generic labels) without being told, refines with
// the annotated parts, and refuses a --no-cfa that disagrees; a resume or warm start with other flags is refused.
TEST(TrainStage, NoFpaRunRecordsItsRepresentationAndGenerationFollowsIt) {
  fs::path dir = make_temp_dir("train_nofpa");
  write_parametric_grasps(dir / "a.csv", 6, 1);
  const model::Representation nofpa{.fpa = false, .cfa = true};
  TrainOptions o;
  o.config = "tiny", o.grasps = dir / "a.csv", o.out = dir / "nofpa", o.epochs = 1, o.steps_per_epoch = 2, o.jobs = 1;
  o.keep_epochs = true, o.representation = nofpa;
  EXPECT_EQ(run_train_stage(dir / "cache", {}, o).representation, nofpa);
  for (const char* f : {"last.ckpt", "epoch_001.ckpt"})
    EXPECT_EQ(model::load_funco_checkpoint(dir / "nofpa" / f).representation, nofpa) << f;
  EXPECT_TRUE(fs::exists(dir / "cache" / "hands" / "parametric.nofpa.bin"));
  EXPECT_FALSE(fs::exists(dir / "cache" / "hands" / "parametric.bin")) << "the no-fpa run built default tensors";

  // The default run on the same cache: its own items, other targets (the no-fpa nodes are links, not parts).
  TrainOptions plain = o;
  plain.out = dir / "plain", plain.representation = {}, plain.keep_epochs = false;
  run_train_stage(dir / "cache", {}, plain);
  std::vector<fs::path> targets;
  for (auto& e : fs::directory_iterator(dir / "cache" / "targets"))
    if (e.path().extension() == ".bin") targets.push_back(e.path());
  std::sort(targets.begin(), targets.end());
  ASSERT_EQ(targets.size(), 2u);
  EXPECT_TRUE(targets[1].string().ends_with(".parametric.nofpa.bin")) << targets[1];
  EXPECT_NE(load_target_set(targets[0]).targets[0].valid, load_target_set(targets[1]).targets[0].valid);

  // Generation on a fresh cache: the no-fpa tensors only, the no-fpa node count and labels.
  const fs::path cache = dir / "gen_cache";
  GenerateOptions g;
  g.hand = "parametric", g.object = "shape+box", g.n = 2, g.seed = 3, g.ckpt = dir / "nofpa" / "last.ckpt", g.jobs = 1;
  GenerateSession session(cache, {}, g.ckpt, 1);
  const GenerateResult a = session.run(g);
  ASSERT_EQ(a.grasps.size(), 2u);
  EXPECT_EQ(a.representation, nofpa);
  EXPECT_FALSE(fs::exists(cache / "hands" / "parametric.bin"));
  const HandTensors t = load_hand_tensors(cache / "hands" / "parametric.nofpa.bin");
  const int nodes = load_hand({}, "parametric", nofpa.options()).functional.valid_parts();
  EXPECT_FALSE(t.fpa);
  EXPECT_EQ(t.valid_count(), nodes);
  EXPECT_NE(nodes, load_hand({}, "parametric").functional.valid_parts());
  EXPECT_TRUE(t.node_attr.block(1, 0, kSlots - 1, 12).isZero()) << "no-fpa nodes carry no part type or digit";
  g.representation = nofpa;  // `generate --no-fpa`: agrees, the same grasps
  const GenerateResult b = session.run(g);
  EXPECT_TRUE(a.grasps[0].T_w.isApprox(b.grasps[0].T_w, 0) && a.grasps[0].q == b.grasps[0].q);
  g.n = 1, g.refinement = GenerateOptions::Refinement::full;
  EXPECT_EQ(session.run(g).grasps.size(), 1u);
  g.representation = model::Representation{.fpa = true, .cfa = false};  // `generate --no-cfa`
  funco::test::expect_input_error([&] { session.run(g); },
                                  {"nofpa/last.ckpt: the checkpoint was trained with fpa=off, cfa=on; --no-cfa asks for fpa=on, cfa=off"});

  TrainOptions resume = o;  // the no-fpa run resumed without the flag
  resume.epochs = 2, resume.representation = {};
  funco::test::expect_input_error([&] { run_train_stage(dir / "cache", {}, resume); },
                                  {"nofpa/last.ckpt", "fpa=off, cfa=on", "asks for fpa=on, cfa=on", "with --no-fpa or into a new --out"});
  TrainOptions warm = o;  // a warm start from it with --no-cfa
  warm.out = dir / "warm", warm.init = dir / "nofpa" / "last.ckpt", warm.representation = {.fpa = true, .cfa = false};
  funco::test::expect_input_error([&] { run_train_stage(dir / "cache", {}, warm); },
                                  {"nofpa/last.ckpt", "--no-cfa asks for fpa=on, cfa=off", "another --init"});
  EXPECT_FALSE(fs::exists(dir / "warm" / "last.ckpt"));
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

namespace {

// loss.csv as numbers per row, without the timing columns (seconds, rows_per_second); empty fields as NaN.
std::vector<std::vector<double>> loss_rows(const fs::path& file) {
  std::istringstream in(funco::read_file(file));
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ls(line);
    for (std::string f; std::getline(ls, f, ',');) row.push_back(f.empty() ? NAN : std::stod(f));
    row.resize(row.size() - 2);
    rows.push_back(row);
  }
  return rows;
}

// Two checkpoints' weights: the L2 norm of their difference relative to the norm of the first (all tensors), and the
// largest element difference; the name of the tensor holding it in `where`.
std::pair<double, double> weight_differences(const fs::path& a, const fs::path& b, std::string& where) {
  auto A = model::load_funco_checkpoint(a), B = model::load_funco_checkpoint(b);
  auto pa = A.model->named_parameters(), pb = B.model->named_parameters();
  double d2 = 0, n2 = 0, worst = 0;
  for (size_t i = 0; i < pa.size(); ++i)
    for (int64_t j = 0; j < pa[i].second.numel(); ++j) {
      const double x = pa[i].second.value().data()[j], y = pb[i].second.value().data()[j];
      d2 += (x - y) * (x - y), n2 += x * x;
      if (std::abs(x - y) > worst) worst = std::abs(x - y), where = pa[i].first;
    }
  return {std::sqrt(d2 / std::max(n2, 1e-30)), worst};
}

// Two run directories of the same training, one process and 2 ranks: every loss of loss.csv within 1e-5
// relative, the last weights within 1e-4 relative L2.
void expect_same_run(const fs::path& one, const fs::path& two, size_t epochs) {
  auto a = loss_rows(one / "loss.csv"), b = loss_rows(two / "loss.csv");
  ASSERT_EQ(a.size(), epochs);
  ASSERT_EQ(b.size(), epochs);
  for (size_t e = 0; e < epochs; ++e) {
    ASSERT_EQ(a[e].size(), b[e].size());
    for (size_t c = 0; c < a[e].size(); ++c) {
      if (std::isnan(a[e][c])) {
        EXPECT_TRUE(std::isnan(b[e][c])) << "epoch " << e + 1 << " column " << c;
        continue;
      }
      EXPECT_NEAR(b[e][c], a[e][c], 1e-5 * std::max(std::abs(a[e][c]), 1e-6)) << "epoch " << e + 1 << " column " << c;
    }
  }
  std::string where;
  const auto [rel, worst] = weight_differences(one / "last.ckpt", two / "last.ckpt", where);
  // Not 1e-5: Adam divides each gradient by its own running RMS, so a gradient that is zero up to rounding (the
  // attention biases a softmax is invariant to, e.g. unit.1.nn_bias.bias) turns float-order noise into steps of
  // up to lr; measured 2.4e-5 relative (largest element 3e-4) after 6 steps, while every loss agrees within 1e-5.
  EXPECT_LT(rel, 1e-4) << "largest difference " << worst << " in " << where;
  std::printf("weights: relative L2 difference %.3g, largest %.3g (%s)\n", rel, worst, where.c_str());
}

// The tiny config on 10 parametric grasps (dir/a.csv, seeded), global batch 3 (shards of 2 + 1 on 2 ranks), 3 steps
// an epoch, shape+box held out, one thread; and the same as `funco` options after the global ones.
TrainOptions tiny_batch3(const fs::path& dir, uint64_t seed) {
  write_parametric_grasps(dir / "a.csv", 10, seed);
  TrainOptions o;
  o.config = "tiny", o.grasps = dir / "a.csv", o.steps_per_epoch = 3, o.batch = 3, o.jobs = 1, o.val_objects = {"shape+box"};
  return o;
}
std::string tiny_batch3_cli(const fs::path& dir) {
  return " --jobs 1 train --config tiny --grasps " + (dir / "a.csv").string() +
         " --steps-per-epoch 3 --batch 3 --val-objects shape+box";
}

}  // namespace

// Data-parallel training (docs/scaling.md): two ranks under mpirun (their own cache, filled by rank 0 first) train
// the tiny config on shards of the same global batch of 3 grasps (2 + 1) as one process: one epoch, then a resume
// from last.ckpt for the second; losses, validation losses (held-out shape+box grasps) and weights agree within
// 1e-5 relative, the weights within 1e-4 (see below), and --keep-epochs kept epoch 1. An error on the ranks ends the job with a message and exit 2.
TEST(TrainStage, TwoMpiRanksMatchOneProcess) {
  FUNCO_REQUIRE_MPIRUN();
  fs::path dir = make_temp_dir("train_mpi");
  TrainOptions o = tiny_batch3(dir, 3);
  o.out = dir / "one", o.epochs = 2;
  TrainResult one = run_train_stage(dir / "cache", {}, o);
  ASSERT_EQ(one.history.size(), 2u);
  EXPECT_EQ(one.val_grasps, 5);
  ASSERT_TRUE(std::isfinite(one.history[1].val_loss));

  const std::string mpirun = test::mpirun_2() + FUNCO_EXE + " --cache " + (dir / "cache2").string() + tiny_batch3_cli(dir) +
                             " --out " + (dir / "two").string();
  const std::string log = (dir / "mpirun.log").string();
  ASSERT_EQ(test::run_shell(mpirun + " --epochs 1 --keep-epochs >" + log + " 2>&1"), 0) << funco::read_file(log);
  EXPECT_TRUE(fs::exists(dir / "two" / "epoch_001.ckpt"));
  ASSERT_EQ(test::run_shell(mpirun + " --epochs 2 --json >" + log + " 2>&1"), 0) << funco::read_file(log);
  const std::string out = funco::read_file(log);
  EXPECT_NE(out.find("\"start_epoch\":1"), std::string::npos) << out;  // resumed, and printed once (rank 0)
  EXPECT_EQ(out.find("\"start_epoch\":1"), out.rfind("\"start_epoch\":1")) << out;

  expect_same_run(dir / "one", dir / "two", 2);

  const int rc = test::run_shell(test::mpirun_2() + FUNCO_EXE + " --cache " +
                           (dir / "cache2").string() + " train --config tiny --grasps " + (dir / "missing.csv").string() +
                           " --out " + (dir / "bad").string() + " >" + log + " 2>&1");
  EXPECT_EQ(rc, 2) << funco::read_file(log);
  EXPECT_NE(funco::read_file(log).find("missing.csv"), std::string::npos) << funco::read_file(log);
  EXPECT_FALSE(fs::exists(dir / "bad" / "last.ckpt"));
}

// --init under mpirun: rank 0 reads the checkpoint and broadcasts its weights (fresh optimiser), so 2 ranks
// warm-started from a trained checkpoint train as one process does from it (losses 1e-5, weights 1e-4).
TEST(TrainStage, TwoMpiRanksInitMatchOneProcess) {
  FUNCO_REQUIRE_MPIRUN();
  fs::path dir = make_temp_dir("train_mpi_init");
  TrainOptions o = tiny_batch3(dir, 4);
  o.out = dir / "start", o.epochs = 1;
  run_train_stage(dir / "cache", {}, o);  // the checkpoint to start from: weights away from the seeded initial ones
  o.init = dir / "start" / "last.ckpt", o.out = dir / "one";
  run_train_stage(dir / "cache", {}, o);
  const std::string log = (dir / "mpirun.log").string();
  ASSERT_EQ(test::run_shell(test::mpirun_2() + FUNCO_EXE + " --cache " + (dir / "cache2").string() + tiny_batch3_cli(dir) +
                            " --init " + o.init.string() + " --out " + (dir / "two").string() + " --epochs 1 >" + log + " 2>&1"),
            0)
      << funco::read_file(log);
  expect_same_run(dir / "one", dir / "two", 1);
}
