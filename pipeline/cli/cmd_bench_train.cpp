// `funco bench train`: rows per second of one training step (forward, backward, the gradient allreduce, Adam) of
// the `cpu` and `paper` configs at their global batch, on one rank and, under mpirun, on all of them: the
// multi-rank row's baseline is perfect scaling (ranks x the one-rank figure), its ratio the scaling efficiency.
// `mpirun -np 2 build/funco bench train` (docs/scaling.md); threads per rank: --jobs, default cores / local ranks.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "datasets/hand/hand_registry.hpp"
#include "models/funco/object_input.hpp"
#include "models/nn/kernels.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/dist/distributed.hpp"
#include "stages/train.hpp"

namespace funco::cli {
namespace {

using Clock = std::chrono::steady_clock;

// A sphere of radius r: exact SDF on a grid of spacing h over [-L, L]^3 (the loss's penetration and contact terms).
struct SphereGrid {
  std::vector<float> values;
  nn::SdfView view;
  SphereGrid(float r, float L = 0.16f, float h = 0.004f) {
    const int n = int(std::lround(2 * L / h)) + 1;
    values.resize(size_t(n) * n * n);
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const float x = -L + h * i, y = -L + h * j, z = -L + h * k;
          values[i + size_t(n) * (j + size_t(n) * k)] = std::sqrt(x * x + y * y + z * z) - r;
        }
    view = {values.data(), {n, n, n}, {-L, -L, -L}, h};
  }
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::vector<BenchResult> bench_train(const Globals& g) {
  const int rank = dist::rank(), ranks = dist::size();
  nn::set_num_threads(dist::threads_per_rank(g.jobs));
  const fs::path data = g.optional_data_dir();
  const std::string hand_name = data.empty() ? "parametric" : "allegro";
  LoadedHand hand = load_hand(data, hand_name);
  HandTensors tensors = make_hand_tensors(hand.model, hand.functional);
  nn::VqVae vq(nn::VqVaeConfig{});
  const float radius = 0.05f;
  SphereGrid grid(radius);
  model::ObjectInput object = model::make_object_input(vq, model::sphere_cloud(vq.config().num_points, radius), radius);
  object.sdf = grid.view;
  std::vector<BenchResult> out;
  if (rank == 0)
    std::fprintf(stderr, "bench train: hand %s, %d rank(s) x %d thread(s)\n", hand_name.c_str(), ranks, nn::num_threads());
  for (const char* cname : {"cpu", "paper"}) {
    model::FuncoConfig cfg = model::FuncoConfig::resolve(cname);
    cfg.object_dim = vq.config().feature_dim() + 4;
    model::FuncoModel net(cfg);
    const model::HandInput hin = model::make_hand_input(tensors, cfg);
    const std::vector<const model::HandInput*> hands{&hin};
    const std::vector<const model::ObjectInput*> objects{&object};
    const model::Schedule sched(cfg);
    nn::Adam adam(net.named_parameters(), {.lr = cfg.lr});
    // One global batch of rows (random states: the cost does not depend on the values), the same on every rank.
    nn::Rng rng(cfg.seed);
    std::vector<model::LossRow> rows;
    for (int64_t i = 0; i < cfg.batch * cfg.timesteps_per_grasp; ++i) {
      model::LossRow r;
      r.t = rng.randint(cfg.T), r.reference = int(rng.randint(hin.references));
      for (auto& v : r.x0) v = 0.3f * rng.normal();
      rows.push_back(r);
    }
    const nn::Tensor eps = nn::Tensor::randn({int64_t(rows.size()), kSlots, 6}, rng);
    auto step = [&](int shards) {
      const auto t0 = Clock::now();
      train_step(net, sched, hands, objects, rows, eps, cfg.timesteps_per_grasp, adam, cfg.clip, nullptr,
                 shards > 1 ? rank : 0, shards);
      return std::chrono::duration<double>(Clock::now() - t0).count();
    };
    // One rank (rank 0; the others wait): a warm-up, then enough steps for ~3 s (one when a step takes longer).
    int64_t reps = 3;
    double one = 0;
    if (rank == 0) {
      const double warm = step(1);
      reps = std::clamp<int64_t>(int64_t(std::ceil(3.0 / std::max(warm, 1e-3))), 1, 50);  // a slow step (paper) once
      std::vector<double> ts;
      for (int64_t i = 0; i < reps; ++i) ts.push_back(step(1));
      one = double(rows.size()) / median(ts);
      std::fprintf(stderr, "  %s: %zu rows per step, 1 rank: %.3f s per step\n", cname, rows.size(), median(ts));
    }
    const std::string p = std::string(cname) + "_train_";
    out.push_back({p + "rows_per_s_1rank", one, "rows/s", std::nullopt, std::nullopt});
    if (ranks > 1) {
      dist::broadcast(&reps, sizeof reps);
      dist::barrier();
      step(ranks);
      std::vector<double> ts;
      for (int64_t i = 0; i < reps; ++i) ts.push_back(step(ranks));  // the allreduce keeps the ranks in step
      const double many = double(rows.size()) / median(ts);
      if (rank == 0) std::fprintf(stderr, "  %s: %d ranks: %.3f s per step\n", cname, ranks, median(ts));
      const std::string n = std::to_string(ranks);
      out.push_back({p + "rows_per_s_" + n + "ranks", many, "rows/s", one * ranks, many / (one * ranks)});
      out.push_back({p + "speedup_" + n + "ranks", many / one, "x", double(ranks), many / one / ranks});
    }
  }
  return out;
}

BenchRegistrar breg("train", bench_train);

}  // namespace
}  // namespace funco::cli
