// `funco generate`: grasps for any annotated hand on an object (cache) or a point-cloud file from a trained
// checkpoint; and `funco bench generate`: per-grasp latency (encode + 20 DDIM steps + IK), batch throughput,
// FLOPs per grasp and training throughput against this machine's GEMM peak measured in the same run.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <Eigen/Core>

#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "datasets/object/split.hpp"
#include "pipeline/core/io.hpp"
#include "models/funco/diffusion.hpp"
#include "models/funco/generator.hpp"
#include "models/funco/object_input.hpp"
#include "models/nn/kernels.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/dist/distributed.hpp"
#include "stages/generate.hpp"
#include "training/optim.hpp"
#include "stages/grasp_files.hpp"

namespace funco::cli {
namespace {

// Every hand x object pair of a sweep (--hands / --objects or --split): one file, records in pair order. Under
// mpirun the pairs are split over the ranks (run_generate_sweep); rank 0 writes --out and reports.
void generate_sweep(const Globals& g, GenerateOptions o, std::vector<std::string> hands, std::vector<std::string> objects,
                    const std::string& split, const std::string& method, const std::string& out) {
  if (out.empty()) throw InputError("generate --hands: --out FILE is required");
  const auto data = objects.empty() ? g.data_dir() : g.optional_data_dir();  // the split needs the data folder
  if (hands.size() == 1 && hands[0] == "all") hands = registered_hands();
  if (objects.empty())
    for (const auto& e : object::read_split(data))
      if (e.present && e.split == split) objects.push_back(e.name);
  if (objects.empty()) throw InputError("generate: no present object in split '" + split + "'");
  o.jobs = dist::threads_per_rank(g.jobs);
  const GenerateSweepResult r = run_generate_sweep(g.cache_dir(), data, o, hands, objects, method);
  if (!dist::is_root()) return;
  write_hand_grasps(out, r.grasps, g.optional_data_dir());
  const model::GenerateTiming& t = r.timing;
  const double n = std::max<double>(1, double(r.grasps.size()));
  nlohmann::json j = {{"grasps", r.grasps.size()}, {"hands", hands}, {"objects", objects}, {"out", out},
                      {"per_grasp_s", {{"encode", t.encode / n}, {"diffusion", t.diffusion / n}, {"ik", t.ik / n}}}};
  emit(g, j, strprintf("%zu grasps (%zu hands x %zu objects) -> %s; per grasp %.4f s\n", r.grasps.size(), hands.size(),
                       objects.size(), out.c_str(), (t.encode + t.diffusion + t.ik) / n));
}

Registrar gen_cmd("generate", "generate grasps: --hand H --object O|--cloud FILE --n N [--ckpt FILE] --out grasps.csv",
                  [](CLI::App& sub, Globals& g) {
  static GenerateOptions o;
  static std::string cloud, ckpt, out, split = "validate", method;
  static std::vector<std::string> hands, objects;
  static double finger_scale = 1.0;
  sub.add_option("--hand", o.hand, "hand (registered name, 'parametric' or an annotation YAML); any annotated hand");
  sub.add_option("--object", o.object, "object of the cache (dataset+name)");
  sub.add_option("--hands", hands, "sweep: these hands ('all': every annotated hand) x --objects (or --split)")->delimiter(',');
  sub.add_option("--objects", objects, "sweep: objects (default: the present objects of --split)")->delimiter(',');
  sub.add_option("--split", split, "sweep: object split for the default objects")->check(CLI::IsMember({"train", "validate"}));
  sub.add_option("--method", method, "sweep: the records' method label (default: funco)");
  sub.add_option("--cloud", cloud, "object point cloud file (x y z per line, object frame, m)");
  sub.add_option("--name", o.name, "object id written to the records (default: the object / cloud+STEM)");
  sub.add_option("--n", o.n, "number of grasps (one batch through the denoiser; per pair in a sweep)")->check(CLI::Range(1, 100000));
  sub.add_option("--ckpt", ckpt, "trained checkpoint (funco train ... --out DIR → DIR/last.ckpt; default: the committed one)");
  sub.add_option("--out", out, "grasp file to write (.csv, .jsonl, .fgs)");
  sub.add_option("--seed", o.seed, "sampling seed")->check(CLI::NonNegativeNumber);
  sub.add_option("--ddim-steps", o.sampling.steps, "DDIM steps, at most the checkpoint's T (at most 100000; default: the checkpoint's, the paper's 20)")
      ->check(CLI::Range(int64_t(1), int64_t(100000)));
  sub.add_option("--eta", o.sampling.eta, "DDIM η: 0 deterministic, 1 the paper's (default: the checkpoint's)")->check(CLI::Range(0.0, 1.0));
  sub.add_option("--noise-scale", o.sampling.noise_scale, "DDIM injected-noise scale (default: the checkpoint's, the paper's 0.2)")->check(CLI::Range(0.0, 100.0));
  auto* refine = sub.add_flag_callback("--refine", [] { o.refinement = GenerateOptions::Refinement::full; },
                        "refine each grasp with the synthesiser's energy (not the paper's method; method += \"+refine\")");
  sub.add_flag_callback("--clear", [] { o.refinement = GenerateOptions::Refinement::clear; },
                        "move each grasp just out of the object: the synthesiser's LM on penetration, self and limits only "
                        "(not the paper's method; method += \"+clear\")")
      ->excludes(refine);
  sub.add_option("--best-of", o.best_of,
                 "with --refine/--clear: generate K candidates per grasp and keep the one of lowest synthesiser energy "
                 "(not the paper's method; the simulator is not used; method += \"+bestK\")")
      ->check(CLI::Range(1, 64));
  sub.add_option("--finger-scale", finger_scale,
                 "every finger link of the hand(s) stretched by S (the records' hand becomes <hand>@fingers<S>, which eval "
                 "simulates scaled); the paper's finger-length study")
      ->check(CLI::Range(kMinFingerScale, kMaxFingerScale));
  static bool no_fpa = false, no_cfa = false;
  sub.add_flag("--no-fpa", no_fpa, "check that the checkpoint was trained without functional part alignment (train --no-fpa); "
                                   "the hands are built with the checkpoint's representation either way, another is refused");
  sub.add_flag("--no-cfa", no_cfa, "check that the checkpoint was trained without canonical frame alignment (train --no-cfa)");
  sub.add_flag("--reclose", o.reclose,
               "with --refine/--clear: give every candidate a second one, the synthesiser's closing from its wrist pose "
               "at a few stand-offs, and keep the lower-energy one (not the paper's method; method += \"+reclose\")");
  sub.callback([&g] {
    if (finger_scale != 1.0) {
      if (hands.size() == 1 && hands[0] == "all") hands = registered_hands();
      if (!o.hand.empty()) o.hand = finger_scaled_name(o.hand, finger_scale);
      for (auto& h : hands) h = finger_scaled_name(h, finger_scale);
    }
    o.cloud = cloud, o.ckpt = ckpt.empty() ? default_model_checkpoint() : std::filesystem::path(ckpt), o.out = out, o.jobs = g.jobs;
    // Either flag states the whole representation, as on `hands` and `train` (the other one absent: on).
    if (no_fpa || no_cfa) o.representation = model::Representation{.fpa = !no_fpa, .cfa = !no_cfa};
    if (!hands.empty()) return generate_sweep(g, o, hands, objects, split, method, out);
    if (o.hand.empty()) throw InputError("generate: give --hand (one hand) or --hands (a sweep)");
    if (dist::size() > 1) throw InputError("generate --hand: runs in one process; under mpirun give a sweep (--hands)");
    GenerateResult r = run_generate_stage(g.cache_dir(), g.optional_data_dir(), o);
    nlohmann::json j = r.to_json();
    j["hand"] = o.hand;
    j["out"] = out;
    const double n = double(r.grasps.size());
    emit(g, j,
         strprintf("%zu grasps for %s%s%s\nper grasp: encode %.4f s, diffusion %.4f s, IK %.5f s (total %.4f s)\n",
                   r.grasps.size(), o.hand.c_str(), out.empty() ? "" : " -> ", out.c_str(), r.timing.encode / n,
                   r.timing.diffusion / n, r.timing.ik / n, (r.timing.encode + r.timing.diffusion + r.timing.ik) / n) +
             strprintf("IK fit of the generated part positions: mean %.2f mm, max %.2f mm\n",
                       1e3 * j["ik_rms_mean_m"].get<double>(), 1e3 * j["ik_rms_max_m"].get<double>()));
  });
});

// ---------------------------------------------------------------- bench

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

template <class F>
double best_seconds(F&& f, int reps) {
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}

// Eigen's GEMM on all engine threads, best of square sizes: the machine's float32 peak for the ratios.
double gemm_peak() {
  double best = 0;
  for (int n : {256, 512}) {
    RowMat a = RowMat::Random(n, n), b = RowMat::Random(n, n), c(n, n);
    Eigen::setNbThreads(nn::num_threads());
    double s = best_seconds([&] { c.noalias() = a * b; }, 10);
    Eigen::setNbThreads(0);
    best = std::max(best, 2.0 * n * n * n / s / 1e9);
  }
  return best;
}


std::vector<BenchResult> bench_generate(const Globals& g) {
  nn::set_num_threads(g.jobs);
  std::vector<BenchResult> out;
  const double peak = gemm_peak();
  std::fprintf(stderr, "bench generate: GEMM peak %.1f GFLOP/s on %d thread(s)\n", peak, nn::num_threads());
  out.push_back({"gemm_peak_reference", peak, "GFLOP/s", std::nullopt, std::nullopt});
  fs::path data = g.optional_data_dir();
  const std::string hand_name = data.empty() ? "parametric" : "allegro";
  LoadedHand hand = load_hand(data, hand_name);
  HandTensors tensors = make_hand_tensors(hand.model, hand.functional);
  nn::VqVae vq(nn::VqVaeConfig{});
  nn::Tensor cloud = model::sphere_cloud(vq.config().num_points, 0.05f);
  const double target = 0.16;  // s per grasp, the paper's figure (batch 1, after warm-up)
  for (const char* cname : {"cpu", "paper"}) {
    model::FuncoConfig cfg = model::FuncoConfig::resolve(cname);
    model::FuncoModel net(cfg);
    model::Generator gen(net, vq, hand.model, hand.functional, tensors);
    gen.generate(cloud, 0.05, "bench+sphere", 1, 1);  // warm-up (buffer pool, caches)
    model::GenerateTiming best{1e30, 1e30, 1e30};
    double best_total = 1e30, best_plain = 1e30;  // plain: every linear through Eigen's GEMM (the baseline)
    uint64_t flops = 0;
    for (int r = 0; r < 5; ++r)
      for (bool plain : {true, false}) {  // interleaved, so both see the same machine
        gen.set_packed_weights(!plain);
        nn::reset_flop_count();
        model::Generated o = gen.generate(cloud, 0.05, "bench+sphere", 1, uint64_t(r + 2));
        double tot = o.timing.encode + o.timing.diffusion + o.timing.ik;
        if (plain) {
          best_plain = std::min(best_plain, tot);
          continue;
        }
        flops = nn::flop_count();
        if (tot < best_total) best_total = tot, best = o.timing;
      }
    gen.set_packed_weights(true);
    {  // where batch-1 time goes: the engine's per-op profile of one more run, largest first
      nn::profile_reset();
      nn::set_profiling(true);
      gen.generate(cloud, 0.05, "bench+sphere", 1, 9);
      nn::set_profiling(false);
      std::vector<std::pair<double, std::string>> ops;
      double total = 0;
      for (auto& [name, pr] : nn::profile_snapshot()) ops.push_back({pr.seconds, name + " x" + std::to_string(pr.calls)}), total += pr.seconds;
      std::sort(ops.rbegin(), ops.rend());
      std::fprintf(stderr, "  %s batch-1 op profile (%.4f s in ops):", cname, total);
      for (size_t i = 0; i < std::min<size_t>(ops.size(), 8); ++i)
        std::fprintf(stderr, " %s %.0f%%;", ops[i].second.c_str(), 100 * ops[i].first / total);
      std::fprintf(stderr, "\n");
    }
    std::string p = std::string(cname) + "_";
    out.push_back({p + "batch1_seconds_per_grasp", best_total, "s", target, best_total / target});
    out.push_back({p + "batch1_plain_gemm_seconds_per_grasp", best_plain, "s", best_total, best_plain / best_total});
    out.push_back({p + "batch1_encode_seconds", best.encode, "s", best_total, best.encode / best_total});
    out.push_back({p + "batch1_diffusion_seconds", best.diffusion, "s", best_total, best.diffusion / best_total});
    out.push_back({p + "batch1_ik_seconds", best.ik, "s", best_total, best.ik / best_total});
    out.push_back({p + "gflop_per_grasp", double(flops) / 1e9, "GFLOP", std::nullopt, std::nullopt});
    const double rate1 = double(flops) / 1e9 / (best.encode + best.diffusion);
    out.push_back({p + "batch1_gflops", rate1, "GFLOP/s", peak, rate1 / peak});
    // Batch 100 through the denoiser.
    nn::reset_flop_count();
    auto t0 = std::chrono::steady_clock::now();
    model::Generated o = gen.generate(cloud, 0.05, "bench+sphere", 100, 7);
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double rate100 = double(nn::flop_count()) / 1e9 / (o.timing.encode + o.timing.diffusion);
    out.push_back({p + "batch100_grasps_per_second", 100.0 / s, "grasp/s", 1.0 / best_total, (100.0 / s) * best_total});
    out.push_back({p + "batch100_gflops", rate100, "GFLOP/s", peak, rate100 / peak});
    std::fprintf(stderr, "  %s: %lld parameters, batch 1 %.4f s/grasp (encode %.4f, diffusion %.4f, IK %.5f; plain GEMM %.4f), %.2f GFLOP; batch 100 %.1f grasp/s\n",
                 cname, (long long)net.num_parameters(), best_total, best.encode, best.diffusion, best.ik, best_plain,
                 double(flops) / 1e9, 100.0 / s);
    // Training throughput: one Adam step on batch × timesteps rows (the config's timesteps, 8 grasps).
    {
      model::HandInput hi = model::make_hand_input(tensors, cfg);
      std::vector<float> sdf(size_t(41 * 41 * 41));
      for (int k = 0; k < 41; ++k)
        for (int j = 0; j < 41; ++j)
          for (int i = 0; i < 41; ++i) {
            double x = -0.1 + 0.005 * i, y = -0.1 + 0.005 * j, z = -0.1 + 0.005 * k;
            sdf[size_t(i + 41 * (j + 41 * k))] = float(std::sqrt(x * x + y * y + z * z) - 0.05);
          }
      model::ObjectInput obj = model::make_object_input(vq, cloud, 0.05);
      obj.sdf = {sdf.data(), {41, 41, 41}, {-0.1f, -0.1f, -0.1f}, 0.005f};
      model::Schedule sched(cfg);
      nn::Rng rng(3);
      std::vector<model::LossRow> rows;
      const int64_t grasps = 8;
      for (int64_t i = 0; i < grasps * cfg.timesteps_per_grasp; ++i) {
        model::LossRow r;
        r.reference = int(rng.randint(hi.references));
        r.t = rng.randint(cfg.T);
        for (int s2 = 0; s2 < kSlots; ++s2)
          for (int c = 0; c < 6; ++c) r.x0[size_t(s2 * 6 + c)] = 0.1f * rng.normal() * hi.valid.data()[s2];
        r.x0[0] = 1.2f;  // wrist outside the object
        rows.push_back(r);
      }
      nn::Tensor eps = nn::Tensor::randn({int64_t(rows.size()), kSlots, 6}, rng);
      nn::Adam adam(net.named_parameters(), {.lr = 1e-4f});
      auto step = [&] {
        adam.zero_grad();
        model::LossTerms L = model::diffusion_loss(net, sched, {&hi}, {&obj}, rows, eps);
        L.total.backward();
        adam.step();
      };
      step();
      nn::reset_flop_count();
      double st = best_seconds(step, 3);
      const double fl = double(nn::flop_count()) / 3 / 1e9;
      out.push_back({p + "train_grasp_timesteps_per_second", double(rows.size()) / st, "rows/s", std::nullopt, std::nullopt});
      out.push_back({p + "train_gflops", fl / st, "GFLOP/s", peak, fl / st / peak});
      std::fprintf(stderr, "  %s training: %.0f grasp-timesteps/s (%.1f GFLOP/s)\n", cname, double(rows.size()) / st, fl / st);
    }
  }
  // The whole of a grasp with the steps after the IK the paper does not have (--refine alone, then ours): the
  // committed checkpoint (trained weights: the refinement's work depends on how near the surface the grasps come) at
  // batch 1, one thread, on the demo box (an analytic shape with an SDF grid), best of 5 after a warm-up.
  GenerateOptions o;
  o.hand = hand_name, o.object = "shape+box", o.n = 1, o.ckpt = default_model_checkpoint(), o.jobs = 1;
  o.refinement = GenerateOptions::Refinement::full;
  GenerateSession session(g.cache_dir(), data, o.ckpt, 1);
  for (bool with_ours : {false, true}) {
    GenerateOptions run = with_ours ? ours(o) : o;
    session.run(run);
    double best = 1e30;
    for (int r = 0; r < 5; ++r) {
      run.seed = uint64_t(r + 2);
      const model::GenerateTiming t = session.run(run).timing;
      best = std::min(best, t.encode + t.diffusion + t.ik);
    }
    out.push_back({with_ours ? "committed_cpu_batch1_ours_seconds_per_grasp" : "committed_cpu_batch1_refine_seconds_per_grasp",
                   best, "s", target, best / target});
    std::fprintf(stderr, "  committed cpu checkpoint, %s: %.4f s/grasp (batch 1, one thread, demo box)\n",
                 with_ours ? ("ours, " + method_suffix(run)).c_str() : "--refine", best);
  }
  nn::set_num_threads(g.jobs);
  return out;
}

BenchRegistrar breg("generate", bench_generate);

}  // namespace
}  // namespace funco::cli
