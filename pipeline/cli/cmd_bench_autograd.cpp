// `funco bench autograd`: the autograd engine's matmul, MLP and attention-block throughput as a
// ratio to this machine's float32 GEMM peak, measured in the same run with Eigen (-march=native).
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <functional>

#include "models/nn/kernels.hpp"
#include "models/nn/modules.hpp"
#include "pipeline/cli/command.hpp"

namespace funco::cli {
namespace {

using namespace funco::nn;
using Clock = std::chrono::steady_clock;

// Best (minimum) seconds per call over enough repetitions to fill ~min_total seconds, after one
// warm-up: the minimum is the figure least disturbed by other processes on a shared machine.
double time_it(const std::function<void()>& fn, double min_total = 0.4, int min_reps = 3) {
  fn();
  std::vector<double> ts;
  double total = 0;
  while (total < min_total || int(ts.size()) < min_reps) {
    auto t0 = Clock::now();
    fn();
    double s = std::chrono::duration<double>(Clock::now() - t0).count();
    ts.push_back(s);
    total += s;
    if (ts.size() >= 200) break;
  }
  return *std::min_element(ts.begin(), ts.end());
}

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Reference: Eigen's own GEMM (its OpenMP parallelisation for threads > 1), best over square sizes
// and the benchmarked shapes, so the peak is not understated by one unlucky size.
double eigen_peak(int threads) {
  double best = 0;
  for (auto [m, k, n] : std::vector<std::array<int64_t, 3>>{
           {256, 256, 256}, {512, 512, 512}, {1024, 1024, 1024}, {256, 256, 1024}, {64, 256, 256}}) {
    RowMat a = RowMat::Random(m, k), b = RowMat::Random(k, n), c(m, n);
    Eigen::setNbThreads(threads);
    double s = time_it([&] { c.noalias() = a * b; }, 0.25);
    Eigen::setNbThreads(0);
    const double r = 2.0 * double(m) * n * k / s / 1e9;
    std::fprintf(stderr, "  eigen %d thread(s) %ldx%ldx%ld: %.1f GFLOP/s\n", threads, long(m), long(k), long(n), r);
    best = std::max(best, r);
  }
  return best;
}

// Throughput reference: every thread runs its own single-threaded Eigen GEMM at the same time
// (no shared panels, no synchronisation inside a product), best over the same sizes.
double eigen_independent_peak(int threads) {
  double best = 0;
  for (auto [m, k, n] : std::vector<std::array<int64_t, 3>>{{256, 256, 256}, {512, 512, 512}, {256, 256, 1024}}) {
    const size_t nt = static_cast<size_t>(threads);
    std::vector<RowMat> a(nt), b(nt), c(nt);
    for (int t = 0; t < threads; ++t) {
      a[size_t(t)] = RowMat::Random(m, k);
      b[size_t(t)] = RowMat::Random(k, n);
      c[size_t(t)] = RowMat(m, n);
    }
    double s = time_it([&] {
#pragma omp parallel for num_threads(threads) schedule(static, 1)
      for (int t = 0; t < threads; ++t) c[size_t(t)].noalias() = a[size_t(t)] * b[size_t(t)];  // serial inside a team
    }, 0.25);
    const double r = 2.0 * double(m) * n * k * threads / s / 1e9;
    std::fprintf(stderr, "  eigen independent x%d %ldx%ldx%ld: %.1f GFLOP/s\n", threads, long(m), long(k), long(n), r);
    best = std::max(best, r);
  }
  return best;
}

struct Block : Module {  // pre-norm transformer block: x + MHA(LN x), then x + MLP(LN x)
  Block(int64_t d, int64_t h, Rng& r) : ln1(d), ln2(d), attn(d, h, r), mlp({d, 4 * d, d}, r, Activation::GELU) {
    register_module("ln1", ln1);
    register_module("ln2", ln2);
    register_module("attn", attn);
    register_module("mlp", mlp);
  }
  Var operator()(const Var& x, const Tensor& mask) const {
    Var h = ln1(x);
    Var y = x + attn(h, h, Var(), mask);
    return y + mlp(ln2(y));
  }
  LayerNorm ln1, ln2;
  MultiHeadAttention attn;
  MLP mlp;
};

bool is_matmul_class(const std::string& op) {
  return op.rfind("matmul", 0) == 0 || op.rfind("linear", 0) == 0;
}

std::vector<BenchResult> run(const Globals& g) {
  set_num_threads(g.jobs);
  std::vector<BenchResult> out;
  double p1 = eigen_peak(1), p2 = eigen_peak(num_threads());
  double p2i = num_threads() > 1 ? eigen_independent_peak(num_threads()) : p1;
  const double peak = std::max({p1, p2, p2i});
  std::fprintf(stderr, "bench autograd: Eigen GEMM peak %.1f GFLOP/s (1 thread), %.1f GFLOP/s (%d threads)\n", p1, p2,
               num_threads());
  out.push_back({"eigen_gemm_peak_1thread", p1, "GFLOP/s", std::nullopt, std::nullopt});
  out.push_back({"eigen_gemm_peak_" + std::to_string(num_threads()) + "threads", p2, "GFLOP/s", p1, p2 / p1});
  out.push_back({"eigen_gemm_peak_" + std::to_string(num_threads()) + "x_independent", p2i, "GFLOP/s", p1, p2i / p1});
  out.push_back({"gemm_peak_reference", peak, "GFLOP/s", std::nullopt, std::nullopt});
  auto rate = [&](const std::string& name, double gflops) { out.push_back({name, gflops, "GFLOP/s", peak, gflops / peak}); };

  Rng rng(1);
  for (auto [m, k, n] : std::vector<std::array<int64_t, 3>>{{64, 256, 256}, {256, 256, 1024}, {1024, 1024, 1024}}) {
    Var a(Tensor::randn({m, k}, rng)), b(Tensor::randn({k, n}, rng));
    double s = time_it([&] {
      NoGradGuard ng;
      Var c = matmul(a, b);
    });
    const std::string name = "matmul_" + std::to_string(m) + "x" + std::to_string(k) + "x" + std::to_string(n);
    const double mine = 2.0 * m * n * k / s / 1e9;
    rate(name, mine);
    // Same shape straight through Eigen (all threads), measured right after: the engine's overhead.
    RowMat ea = RowMat::Random(m, k), eb = RowMat::Random(k, n), ec(m, n);
    Eigen::setNbThreads(num_threads());
    double se = time_it([&] { ec.noalias() = ea * eb; });
    Eigen::setNbThreads(0);
    const double eig = 2.0 * m * n * k / se / 1e9;
    out.push_back({name + "_vs_eigen_same_shape", mine, "GFLOP/s", eig, mine / eig});
  }

  // Returns GFLOP/s from the engine's own FLOP counter over one call of fn.
  auto counted = [&](const std::function<void()>& fn) {
    reset_flop_count();
    fn();
    double flops = double(flop_count());
    double s = time_it(fn);
    return flops / s / 1e9;
  };
  {
    MLP mlp({256, 1024, 1024, 256}, rng, Activation::GELU);
    Tensor x = Tensor::randn({512, 256}, rng);
    rate("mlp_256-1024-1024-256_b512_forward", counted([&] {
      NoGradGuard ng;
      Var y = mlp(Var(x));
    }));
    auto fb = [&] {
      mlp.zero_grad();
      Var y = mlp(Var(x, true));
      sum(y).backward();
    };
    rate("mlp_256-1024-1024-256_b512_forward_backward", counted(fb));
  }
  {
    const int64_t B = 8, L = 64, D = 256, H = 8;
    Block blk(D, H, rng);
    Tensor x = Tensor::randn({B, L, D}, rng);
    Tensor mask = Tensor::ones({B, L});
    for (int64_t b = 0; b < B; ++b)
      for (int64_t j = L - b * 4; j < L; ++j) mask.data()[b * L + j] = 0;  // ragged key masks
    rate("transformer_block_b8_l64_d256_h8_forward", counted([&] {
      NoGradGuard ng;
      Var y = blk(Var(x), mask);
    }));
    auto fb = [&] {
      blk.zero_grad();
      Var y = blk(Var(x, true), mask);
      sum(y).backward();
    };
    rate("transformer_block_b8_l64_d256_h8_forward_backward", counted(fb));
    // Per-op profile of forward+backward: the largest non-matmul op against all matmul-class time.
    profile_reset();
    set_profiling(true);
    for (int i = 0; i < 10; ++i) fb();
    set_profiling(false);
    double mm = 0, total = 0, worst = 0;
    std::string worst_name = "none";
    for (auto& [name, p] : profile_snapshot()) {
      total += p.seconds;
      if (is_matmul_class(name)) {
        mm += p.seconds;
      } else if (p.seconds > worst) {
        worst = p.seconds;
        worst_name = name;
      }
      std::fprintf(stderr, "  %-28s %9.3f ms/iter  %5zu calls/iter\n", name.c_str(), p.seconds * 100.0, size_t(p.calls / 10));
    }
    out.push_back({"block_fwd_bwd_largest_non_matmul_op_vs_matmul_time[" + worst_name + "]", worst / mm, "ratio", std::nullopt,
                   std::nullopt});
    out.push_back({"block_fwd_bwd_matmul_share_of_op_time", mm / total, "ratio", std::nullopt, std::nullopt});
  }
  set_num_threads(0);
  return out;
}

BenchRegistrar breg("autograd", run);

}  // namespace
}  // namespace funco::cli
