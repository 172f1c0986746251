#include "models/nn/vqvae.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "pipeline/core/error.hpp"

namespace funco::nn {

// ---------------------------------------------------------------- config

void VqVaeConfig::validate() const {
  auto bad = [](const std::string& what) { throw std::invalid_argument("VqVaeConfig: " + what); };
  if (encoder.centres < 1) bad("encoder.centres must be >= 1");
  if (encoder.group < 1) bad("encoder.group must be >= 1");
  if (num_points < encoder.centres || (encoder.radius == 0 && num_points < encoder.group))
    bad("num_points " + std::to_string(num_points) + " is fewer than the centres or the kNN group size");
  if (code_groups < 1 || encoder.out % code_groups != 0)
    bad("encoder.out " + std::to_string(encoder.out) + " is not a multiple of code_groups " + std::to_string(code_groups));
  if (codebook_size < 1) bad("codebook_size must be >= 1");
  if (points_per_patch < 1) bad("points_per_patch must be >= 1");
  if (!(commitment >= 0)) bad("commitment must be >= 0");
  if (encoder.mlp.empty()) bad("encoder.mlp must have at least one layer");
  for (int64_t w : encoder.mlp) if (w < 1) bad("encoder.mlp widths must be positive");
  for (int64_t w : decoder) if (w < 1) bad("decoder widths must be positive");
  // Upper bounds far above any real encoder (the committed one has ~0.3 M parameters), so that a damaged or hostile
  // checkpoint is refused here instead of allocating terabytes.
  if (num_points > (1 << 20) || encoder.centres > 65536 || encoder.group > 65536 || points_per_patch > 65536)
    bad("num_points <= 2^20, centres, group and points_per_patch <= 65536");
  if (encoder.out < 1 || encoder.out > 65536 || codebook_size > (1 << 20))
    bad("feature_dim must be in 1..65536, codebook_size <= 2^20");
  if (encoder.mlp.size() > 64 || decoder.size() > 64) bad("encoder.mlp and decoder have at most 64 layers");
  for (int64_t w : encoder.mlp) if (w > 65536) bad("encoder.mlp widths must be <= 65536");
  for (int64_t w : decoder) if (w > 65536) bad("decoder widths must be <= 65536");
  if (weight_count() > 2e9) bad("more than 2e9 parameters (widths, codebook_size or points_per_patch too large)");
}

double VqVaeConfig::weight_count() const {
  auto chain = [](int64_t in, const std::vector<int64_t>& widths, int64_t out) {
    double n = 0, prev = double(in);
    for (int64_t w : widths) n += prev * double(w), prev = double(w);
    return n + prev * double(out);
  };
  return chain(3, encoder.mlp, encoder.out) + chain(encoder.out + 3, decoder, 3 * points_per_patch) +
         double(codebook_size) * double(code_dim());
}

std::string VqVaeConfig::to_json() const {
  nlohmann::json j = {{"model", "vqvae"},
                      {"num_points", num_points},
                      {"centres", encoder.centres},
                      {"group", encoder.group},
                      {"radius", encoder.radius},
                      {"local_scale", encoder.local_scale},
                      {"encoder_mlp", encoder.mlp},
                      {"feature_dim", encoder.out},
                      {"code_groups", code_groups},
                      {"codebook_size", codebook_size},
                      {"points_per_patch", points_per_patch},
                      {"decoder", decoder},
                      {"commitment", commitment},
                      {"seed", seed}};
  return j.dump();
}

VqVaeConfig VqVaeConfig::from_json(const std::string& text, const std::string& where) {
  VqVaeConfig c;
  try {
    nlohmann::json j = nlohmann::json::parse(text);
    if (j.value("model", std::string()) != "vqvae") fail_input(where, "config is not a VQ-VAE config (model != \"vqvae\")");
    c.num_points = j.at("num_points").get<int64_t>();
    c.encoder.centres = j.at("centres").get<int64_t>();
    c.encoder.group = j.at("group").get<int64_t>();
    c.encoder.radius = j.at("radius").get<float>();
    c.encoder.local_scale = j.at("local_scale").get<float>();
    c.encoder.mlp = j.at("encoder_mlp").get<std::vector<int64_t>>();
    c.encoder.out = j.at("feature_dim").get<int64_t>();
    c.code_groups = j.at("code_groups").get<int64_t>();
    c.codebook_size = j.at("codebook_size").get<int64_t>();
    c.points_per_patch = j.at("points_per_patch").get<int64_t>();
    c.decoder = j.at("decoder").get<std::vector<int64_t>>();
    c.commitment = j.at("commitment").get<float>();
    c.seed = j.at("seed").get<uint64_t>();
    c.validate();
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    fail_input(where, std::string("bad VQ-VAE config: ") + e.what());
  }
  return c;
}

Tensor ObjectCode::conditioning() const {
  const int64_t M = features.size(0), F = features.size(1);
  Tensor o = Tensor::empty({M, F + 4});
  Tensor f = features.contiguous(), c = centres.contiguous();
  for (int64_t m = 0; m < M; ++m) {
    float* row = o.data() + m * (F + 4);
    std::copy_n(f.data() + m * F, F, row);
    std::copy_n(c.data() + m * 3, 3, row + F);
    row[F + 3] = scale;
  }
  return o;
}

// ---------------------------------------------------------------- model

namespace {
std::vector<int64_t> decoder_dims(const VqVaeConfig& c) {
  c.validate();
  std::vector<int64_t> d{c.feature_dim() + 3};
  d.insert(d.end(), c.decoder.begin(), c.decoder.end());
  d.push_back(3 * c.points_per_patch);
  return d;
}
}  // namespace

VqVae::VqVae(const VqVaeConfig& cfg)
    : cfg_(cfg), init_rng_(cfg.seed), encoder_(cfg.encoder, init_rng_), decoder_(decoder_dims(cfg), init_rng_) {
  register_module("encoder", encoder_);
  register_module("decoder", decoder_);
  const float a = 1.f / float(cfg.codebook_size);  // VQ-VAE reference init; training re-seeds from data
  codebook = register_parameter("codebook", Tensor::uniform({cfg.codebook_size, cfg.code_dim()}, init_rng_, -a, a));
}

NormalizedCloud VqVae::prepare(const Tensor& points) { return normalize_cloud(canonical_order(points)); }

Var VqVae::decode_graph(const Var& zq, const Tensor& centres) const {
  const int64_t B = centres.size(0), M = centres.size(1), P = cfg_.points_per_patch;
  Var in = concat({zq, Var(centres)}, -1);
  // The decoder works in the same patch-local units as the encoder's relative coordinates.
  Var off = reshape(decoder_(in), {B, M, P, 3}) * (1.f / cfg_.encoder.local_scale);
  return reshape(off + Var(centres.unsqueeze(2)), {B, M * P, 3});
}

VqLoss VqVae::forward_loss(const Tensor& points) const {
  if (points.dim() != 3 || points.size(2) != 3)
    throw std::invalid_argument("VqVae::forward_loss: points must be [B, N, 3], got " + shape_str(points.shape()));
  const int64_t B = points.size(0), M = cfg_.patches(), G = cfg_.code_groups, D = cfg_.code_dim();
  SetAbstraction::Output sa = encoder_(points);
  Var z = reshape(sa.features, {B, M, G, D});
  Quantized q = vector_quantize(z, codebook);
  VqLoss out;
  out.codebook = mse(q.quantized, detach(z));
  out.commitment = mse(z, detach(q.quantized));
  Var rec = decode_graph(reshape(q.straight_through, {B, M, G * D}), sa.centres);
  out.chamfer = mean(chamfer_distance(rec, Var(points)));
  out.total = out.chamfer + out.codebook + out.commitment * cfg_.commitment;
  out.codes = q.codes;
  out.latents = z.value().contiguous().reshape({B * M * G, D});
  out.reconstruction = rec.value();
  return out;
}

ObjectCode VqVae::encode(const Tensor& points) const {
  NoGradGuard ng;
  NormalizedCloud nc = prepare(points);
  const int64_t M = cfg_.patches(), G = cfg_.code_groups, D = cfg_.code_dim();
  // The encoder was trained on num_points-point clouds: a denser cloud would make the kNN patches smaller than
  // in training, so it is thinned to an even stride of its canonical order (still a function of the set).
  Tensor in = nc.points;
  const int64_t N = in.size(0), P = cfg_.num_points;
  if (N > P) {
    std::vector<float> v(size_t(P * 3));
    const Tensor dense = in.contiguous();
    const float* src = dense.data();
    for (int64_t i = 0; i < P; ++i)
      for (int k = 0; k < 3; ++k) v[size_t(3 * i + k)] = src[3 * (i * N / P) + k];
    in = Tensor::from({P, 3}, v);
  }
  SetAbstraction::Output sa = encoder_(in.unsqueeze(0));
  Quantized q = vector_quantize(reshape(sa.features, {M, G, D}), codebook);
  ObjectCode c;
  c.codes = q.codes;
  c.features = q.quantized.value().contiguous().reshape({M, G * D});
  c.centres = sa.centres.reshape({M, 3});
  c.origin = nc.origin;
  c.scale = nc.scale;
  return c;
}

Tensor VqVae::decode(const ObjectCode& code) const {
  const int64_t M = cfg_.patches(), F = cfg_.feature_dim();
  if (code.features.shape() != Shape{M, F} || code.centres.shape() != Shape{M, 3})
    throw std::invalid_argument("VqVae::decode: code features " + shape_str(code.features.shape()) + " / centres " +
                                shape_str(code.centres.shape()) + " do not match this model's [" + std::to_string(M) +
                                ", " + std::to_string(F) + "] / [" + std::to_string(M) + ", 3]");
  NoGradGuard ng;
  Var rec = decode_graph(Var(code.features.unsqueeze(0)), code.centres.contiguous().unsqueeze(0));
  return rec.value().reshape({M * cfg_.points_per_patch, 3});
}

Tensor VqVae::reconstruct(const Tensor& points) const {
  ObjectCode c = encode(points);
  Tensor r = decode(c).clone();
  for (int64_t i = 0; i < r.size(0); ++i)
    for (int k = 0; k < 3; ++k) r.data()[3 * i + k] = r.data()[3 * i + k] * c.scale + c.origin[size_t(k)];
  return r;
}

int64_t VqVae::restart_dead_codes(const Tensor& latents0, const std::vector<int64_t>& counts, Rng& rng) {
  const int64_t K = cfg_.codebook_size, D = cfg_.code_dim();
  if (latents0.dim() != 2 || latents0.size(1) != D || latents0.size(0) < 1 || int64_t(counts.size()) != K)
    throw std::invalid_argument("VqVae::restart_dead_codes: latents " + shape_str(latents0.shape()) + " and " +
                                std::to_string(counts.size()) + " counts for a [" + std::to_string(K) + ", " +
                                std::to_string(D) + "] codebook");
  Tensor lat = latents0.contiguous();
  // Spread of the latents: the restart noise keeps duplicated picks from staying identical.
  double var = 0, mu = 0;
  for (int64_t i = 0; i < lat.numel(); ++i) mu += lat.data()[i];
  mu /= double(lat.numel());
  for (int64_t i = 0; i < lat.numel(); ++i) var += (lat.data()[i] - mu) * (lat.data()[i] - mu);
  const float noise = 0.01f * float(std::sqrt(var / double(lat.numel())));
  float* cb = codebook.mutable_value().data();
  int64_t n = 0;
  for (int64_t k = 0; k < K; ++k) {
    if (counts[size_t(k)] != 0) continue;
    const float* src = lat.data() + rng.randint(lat.size(0)) * D;
    for (int64_t j = 0; j < D; ++j) cb[k * D + j] = src[j] + noise * rng.normal();
    ++n;
  }
  return n;
}

double evaluate_chamfer(const VqVae& model, const std::vector<Tensor>& clouds) {
  if (clouds.empty()) throw std::invalid_argument("evaluate_chamfer: no clouds");
  NoGradGuard ng;
  double s = 0;
  for (const Tensor& c : clouds) {
    ObjectCode code = model.encode(c);
    NormalizedCloud nc = VqVae::prepare(c);
    s += chamfer_distance(Var(model.decode(code)), Var(nc.points)).item();
  }
  return s / double(clouds.size());
}

}  // namespace funco::nn
