#include "training/vqvae_training.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "pipeline/core/error.hpp"
#include "training/checkpoint.hpp"

namespace funco::nn {

void save_vqvae(const std::filesystem::path& path, const VqVae& model, const Adam* optim) {
  save_training_state(path, model.config().to_json(), model, optim);
}

void check_vqvae_weights(const VqVaeConfig& cfg, const Checkpoint& ck, const std::string& prefix, const std::string& where) {
  double stored = 0;
  for (auto& [name, t] : ck.tensors)
    if (name.rfind(prefix, 0) == 0) stored += double(t.numel());
  if (cfg.weight_count() > stored)
    fail_input(where, "its VQ-VAE config needs at least " + std::to_string(int64_t(cfg.weight_count())) +
                          " weights, the checkpoint holds " + std::to_string(int64_t(stored)));
}

std::unique_ptr<VqVae> load_vqvae(const std::filesystem::path& path) {
  Checkpoint ck = load_checkpoint(path);
  const VqVaeConfig cfg = VqVaeConfig::from_json(ck.config, path.string());
  check_vqvae_weights(cfg, ck, "model.", path.string());
  auto m = std::make_unique<VqVae>(cfg);
  load_model(ck, *m, path.string());
  return m;
}

namespace {
// One augmented, normalised training cloud [num_points, 3] written into `dst`.
void augment(const Tensor& cloud, int64_t n, const VqTrainOptions& o, Rng& rng, float* dst) {
  const int64_t N = cloud.size(0);
  Tensor c = cloud.contiguous();
  std::vector<int64_t> pick(static_cast<size_t>(N));
  std::iota(pick.begin(), pick.end(), 0);
  if (N >= n) {  // partial Fisher–Yates: a random n-subset
    for (int64_t i = 0; i < n; ++i) std::swap(pick[size_t(i)], pick[size_t(i + rng.randint(N - i))]);
  } else {
    pick.resize(size_t(n));
    for (int64_t i = N; i < n; ++i) pick[size_t(i)] = rng.randint(N);
  }
  const float th = o.rotate_z ? rng.uniform(0.f, 6.2831853f) : 0.f, cs = std::cos(th), sn = std::sin(th);
  float s[3];
  for (float& v : s) v = 1.f + rng.uniform(-o.scale_jitter, o.scale_jitter);
  Tensor p = Tensor::empty({n, 3});
  for (int64_t i = 0; i < n; ++i) {
    const float* q = c.data() + 3 * pick[size_t(i)];
    float x = q[0] * s[0], y = q[1] * s[1], z = q[2] * s[2];
    p.data()[3 * i] = cs * x - sn * y;
    p.data()[3 * i + 1] = sn * x + cs * y;
    p.data()[3 * i + 2] = z;
  }
  NormalizedCloud nc = normalize_cloud(p);
  for (int64_t i = 0; i < 3 * n; ++i) dst[i] = nc.points.data()[i] + o.point_jitter * rng.normal();
}
}  // namespace

std::vector<VqEpochStats> train_vqvae(VqVae& model, const std::vector<Tensor>& clouds, int64_t epochs, uint64_t seed,
                                      const VqProgress& progress, const VqTrainOptions& opt) {
  const VqVaeConfig& cfg = model.config();
  if (clouds.empty()) throw std::invalid_argument("train_vqvae: no training clouds");
  if (opt.batch < 1) throw std::invalid_argument("train_vqvae: batch must be >= 1");
  for (size_t i = 0; i < clouds.size(); ++i) {
    const Tensor& c = clouds[i];
    if (c.dim() != 2 || c.size(1) != 3 || c.size(0) < 2)
      throw std::invalid_argument("train_vqvae: cloud " + std::to_string(i) + " must be [N >= 2, 3], got " + shape_str(c.shape()));
    for (float v : c.to_vector())
      if (!std::isfinite(v)) throw std::invalid_argument("train_vqvae: cloud " + std::to_string(i) + " has a non-finite coordinate");
  }
  Rng rng(seed);
  Adam adam(model.named_parameters(), {.lr = opt.lr});
  const int64_t n = cfg.num_points, K = cfg.codebook_size, C = int64_t(clouds.size());
  std::vector<int64_t> order(static_cast<size_t>(C)), since_restart(static_cast<size_t>(K), 0),
      epoch_counts(static_cast<size_t>(K));
  std::iota(order.begin(), order.end(), 0);
  std::vector<VqEpochStats> history;
  int64_t step = 0;
  for (int64_t e = 0; e < epochs; ++e) {
    auto t0 = std::chrono::steady_clock::now();
    for (int64_t i = C - 1; i > 0; --i) std::swap(order[size_t(i)], order[size_t(rng.randint(i + 1))]);
    std::fill(epoch_counts.begin(), epoch_counts.end(), 0);
    VqEpochStats st;
    st.epoch = e;
    int64_t batches = 0;
    for (int64_t b0 = 0; b0 < C; b0 += opt.batch) {
      const int64_t B = std::min(opt.batch, C - b0);
      Tensor x = Tensor::empty({B, n, 3});
      for (int64_t b = 0; b < B; ++b) augment(clouds[size_t(order[size_t(b0 + b)])], n, opt, rng, x.data() + b * n * 3);
      if (step == 0) {  // data-dependent codebook init: every code starts on an encoder output
        NoGradGuard ng;
        st.restarted += model.restart_dead_codes(model.forward_loss(x).latents, std::vector<int64_t>(size_t(K), 0), rng);
      }
      adam.zero_grad();
      VqLoss L = model.forward_loss(x);
      L.total.backward();
      if (opt.clip > 0) clip_grad_norm(model.parameters(), opt.clip);
      adam.step();
      ++step;
      for (int64_t c : L.codes.data) ++since_restart[size_t(c)], ++epoch_counts[size_t(c)];
      if (opt.restart_every > 0 && step % opt.restart_every == 0) {
        st.restarted += model.restart_dead_codes(L.latents, since_restart, rng);
        std::fill(since_restart.begin(), since_restart.end(), 0);
      }
      st.chamfer += L.chamfer.item();
      st.codebook_loss += L.codebook.item();
      st.commitment_loss += L.commitment.item();
      ++batches;
    }
    st.chamfer /= double(batches);
    st.codebook_loss /= double(batches);
    st.commitment_loss /= double(batches);
    const double total = double(std::accumulate(epoch_counts.begin(), epoch_counts.end(), int64_t(0)));
    double ent = 0;
    for (int64_t c : epoch_counts)
      if (c > 0) {
        ++st.codes_used;
        const double p = double(c) / total;
        ent -= p * std::log(p);
      }
    st.perplexity = std::exp(ent);
    st.steps = step;
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    history.push_back(st);
    if (progress) progress(st);
  }
  return history;
}

VqTrainResult train_vqvae(const std::vector<Tensor>& clouds, const VqVaeConfig& cfg, int64_t epochs, uint64_t seed,
                          const VqProgress& progress, const VqTrainOptions& opt) {
  VqTrainResult r;
  r.model = std::make_unique<VqVae>(cfg);
  r.history = train_vqvae(*r.model, clouds, epochs, seed, progress, opt);
  return r;
}

}  // namespace funco::nn
