// Object VQ-VAE: Chamfer distance (values against brute force, gradients against finite differences),
// set abstraction, shapes and input errors, point-order invariance, determinism, dead-code restarts,
// checkpoints, and a tiny model learning to reconstruct procedural spheres / boxes / cylinders.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>

#include <gmock/gmock.h>
#include <nlohmann/json.hpp>

#include "models/nn/vqvae.hpp"
#include "pipeline/core/error.hpp"
#include "tests/support/gradcheck.hpp"
#include "tests/support/support.hpp"
#include "training/checkpoint.hpp"
#include "training/vqvae_training.hpp"

using namespace funco::nn;
using namespace funco::nn::test;
namespace fs = std::filesystem;

namespace {

fs::path tmpdir() {
  const char* e = std::getenv("FUNCO_TEST_TMP");
  fs::path d = fs::path(e ? e : fs::temp_directory_path().string()) / "vqvae_tests";
  fs::create_directories(d);
  return d;
}

// A random sphere, box or cylinder: size and offset drawn once, then sampled as often as wanted.
struct Solid {
  int kind;           // 0 sphere (radius a), 1 box (half-sides a, b, c), 2 cylinder (radius a, half-height c)
  float o[3], a, b, c;
};
Solid random_solid(int kind, Rng& r) {
  Solid s{kind, {r.uniform(-0.2f, 0.2f), r.uniform(-0.2f, 0.2f), r.uniform(-0.2f, 0.2f)}, 0, 0, 0};
  s.a = r.uniform(0.03f, 0.12f), s.b = r.uniform(0.03f, 0.12f), s.c = r.uniform(0.03f, 0.12f);
  return s;
}
// n area-uniform surface samples.
Tensor sample_surface(const Solid& sd, int64_t n, Rng& r) {
  Tensor p = Tensor::empty({n, 3});
  const float a = sd.a, b = sd.b, c = sd.c;
  for (int64_t i = 0; i < n; ++i) {
    float x = 0, y = 0, z = 0;
    if (sd.kind == 0) {  // normalised Gaussian direction
      float g[3] = {r.normal(), r.normal(), r.normal()};
      float l = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]) + 1e-12f;
      x = a * g[0] / l, y = a * g[1] / l, z = a * g[2] / l;
    } else if (sd.kind == 1) {  // pick a face pair by area
      const float ab = a * b, bc = b * c, ac = a * c, u = r.uniform(0.f, ab + bc + ac);
      const float s = r.uniform() < 0.5f ? -1.f : 1.f, s1 = r.uniform(-1.f, 1.f), s2 = r.uniform(-1.f, 1.f);
      if (u < ab) x = a * s1, y = b * s2, z = c * s;
      else if (u < ab + bc) x = a * s, y = b * s1, z = c * s2;
      else x = a * s1, y = b * s, z = c * s2;
    } else {  // side (2π a · 2c) vs two caps (2 π a²)
      const float side = 2 * a * 2 * c, caps = 2 * a * a, th = r.uniform(0.f, 6.2831853f);
      if (r.uniform(0.f, side + caps) < side) {
        x = a * std::cos(th), y = a * std::sin(th), z = r.uniform(-c, c);
      } else {
        const float rr = a * std::sqrt(r.uniform());
        x = rr * std::cos(th), y = rr * std::sin(th), z = r.uniform() < 0.5f ? -c : c;
      }
    }
    p.data()[3 * i] = x + sd.o[0], p.data()[3 * i + 1] = y + sd.o[1], p.data()[3 * i + 2] = z + sd.o[2];
  }
  return p;
}
Tensor procedural_cloud(int64_t n, int kind, Rng& r) { return sample_surface(random_solid(kind, r), n, r); }

std::vector<Tensor> procedural_set(int64_t count, int64_t n, uint64_t seed) {
  Rng r(seed);
  std::vector<Tensor> out;
  for (int64_t i = 0; i < count; ++i) out.push_back(procedural_cloud(n, int(i % 3), r));
  return out;
}

VqVaeConfig tiny_config() {
  VqVaeConfig c;
  c.num_points = 128;
  c.encoder.centres = 8;
  c.encoder.group = 16;
  c.encoder.local_scale = 2.5f;
  c.encoder.mlp = {32, 64};
  c.encoder.out = 16;
  c.code_groups = 4;
  c.codebook_size = 64;
  c.points_per_patch = 16;
  c.decoder = {64, 64};
  c.seed = 7;
  return c;
}

double brute_chamfer(const Tensor& a, const Tensor& b) {
  auto one_way = [](const Tensor& p, const Tensor& q) {
    double s = 0;
    for (int64_t i = 0; i < p.size(0); ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (int64_t j = 0; j < q.size(0); ++j) {
        double d = 0;
        for (int k = 0; k < 3; ++k) {
          double t = double(p.at({i, k})) - q.at({j, k});
          d += t * t;
        }
        best = std::min(best, d);
      }
      s += best;
    }
    return s / double(p.size(0));
  };
  return one_way(a, b) + one_way(b, a);
}

std::vector<float> values(const Module& m) {
  std::vector<float> v;
  for (auto& p : m.parameters()) {
    auto x = p.value().to_vector();
    v.insert(v.end(), x.begin(), x.end());
  }
  return v;
}

}  // namespace

// ------------------------------------------------------------------ Chamfer

TEST(VqChamfer, MatchesBruteForce) {
  Tensor a = rand_uniform({2, 9, 3}, 11), b = rand_uniform({2, 6, 3}, 12);
  Tensor cd = chamfer_distance(Var(a), Var(b)).value();
  ASSERT_EQ(cd.shape(), (Shape{2}));
  for (int64_t i = 0; i < 2; ++i)
    EXPECT_NEAR(cd.at({i}), brute_chamfer(a.slice(0, i, i + 1).reshape({9, 3}), b.slice(0, i, i + 1).reshape({6, 3})), 1e-5);
  Tensor a0 = a.slice(0, 0, 1).reshape({9, 3}), b0 = b.slice(0, 0, 1).reshape({6, 3});
  EXPECT_NEAR(chamfer_distance(Var(a0), Var(b0)).item(), brute_chamfer(a0, b0), 1e-5) << "unbatched";
  EXPECT_NEAR(chamfer_distance(Var(a0), Var(a0)).item(), 0.0, 1e-5) << "identical sets";
  EXPECT_THROW(chamfer_distance(Var(a), Var(b0)), std::invalid_argument);
  EXPECT_THROW(chamfer_distance(Var(Tensor({2, 4})), Var(b0)), std::invalid_argument);
}

TEST(VqChamfer, GradientsMatchFiniteDifferences) {
  // Points spread well apart relative to the FD step so the arg-min pairs do not switch.
  Tensor a = rand_uniform({2, 7, 3}, 21, -2.f, 2.f), b = rand_uniform({2, 5, 3}, 22, -2.f, 2.f);
  GradCheckOptions o;
  o.eps = 1e-3f;
  EXPECT_GRADCHECK("chamfer", [](const std::vector<Var>& v) { return chamfer_distance(v[0], v[1]); }, {a, b}, o);
  EXPECT_GRADCHECK("chamfer_unbatched",
                   [](const std::vector<Var>& v) { return chamfer_distance(v[0], v[1]); },
                   {a.slice(0, 1, 2).reshape({7, 3}), b.slice(0, 1, 2).reshape({5, 3})}, o);
}

// ------------------------------------------------------------------ point-set helpers

TEST(VqPointSets, NormaliseAndCanonicalOrder) {
  Tensor p = Tensor::from({4, 3}, {1, 0, 0, 3, 0, 0, 2, 2, 0, 2, -2, 0});
  NormalizedCloud nc = normalize_cloud(p);
  EXPECT_FLOAT_EQ(nc.origin[0], 2.f);
  EXPECT_FLOAT_EQ(nc.origin[1], 0.f);
  EXPECT_FLOAT_EQ(nc.scale, 2.f);
  EXPECT_EQ(nc.points.to_vector(), (std::vector<float>{-0.5f, 0, 0, 0.5f, 0, 0, 0, 1, 0, 0, -1, 0}));
  Tensor c = canonical_order(p);
  EXPECT_EQ(c.to_vector(), (std::vector<float>{1, 0, 0, 2, -2, 0, 2, 2, 0, 3, 0, 0}));
  EXPECT_THROW(normalize_cloud(Tensor::ones({5, 3})), std::invalid_argument) << "zero scale";
  Tensor bad = p.clone();
  bad.data()[4] = std::nanf("");
  EXPECT_THROW(normalize_cloud(bad), std::invalid_argument);
  EXPECT_THROW(canonical_order(bad), std::invalid_argument);
  EXPECT_THROW(canonical_order(Tensor({4, 2})), std::invalid_argument);
}

TEST(VqPointSets, SetAbstractionGroupsAroundFpsCentres) {
  Rng r(3);
  SetAbstractionConfig sc;
  sc.centres = 5;
  sc.group = 6;
  sc.mlp = {8};
  sc.out = 4;
  SetAbstraction sa(sc, r);
  Tensor pts = rand_uniform({2, 40, 3}, 5);
  auto out = sa(pts);
  ASSERT_EQ(out.centres.shape(), (Shape{2, 5, 3}));
  ASSERT_EQ(out.groups.shape, (Shape{2, 5, 6}));
  ASSERT_EQ(out.features.shape(), (Shape{2, 5, 4}));
  // Centres are FPS points (first = point 0); groups are their 6 nearest neighbours (closest = itself).
  Index fps = farthest_point_sample(pts, 5);
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t m = 0; m < 5; ++m) {
      for (int k = 0; k < 3; ++k) EXPECT_EQ(out.centres.at({b, m, k}), pts.at({b, fps.data[size_t(b * 5 + m)], k}));
      EXPECT_EQ(out.groups.data[size_t((b * 5 + m) * 6)], fps.data[size_t(b * 5 + m)]);
    }
  // The feature of a patch is the same when computed from its group alone (max-pool over members).
  Tensor single = Tensor::empty({1, 40, 3});
  single.copy_from(pts.slice(0, 1, 2));
  EXPECT_EQ(sa(single).features.value().to_vector(), out.features.value().slice(0, 1, 2).contiguous().to_vector())
      << "batch entries are independent";
  sc.radius = 0.3f;
  Rng r2(3);
  SetAbstraction ball(sc, r2);
  auto ob = ball(pts);
  EXPECT_EQ(ob.features.shape(), (Shape{2, 5, 4}));
  EXPECT_THROW(sa(rand_uniform({1, 4, 3}, 1)), std::invalid_argument) << "fewer points than centres";
  EXPECT_THROW(sa(rand_uniform({40, 3}, 1)), std::invalid_argument) << "unbatched";
}

// ------------------------------------------------------------------ model

TEST(VqVae, ShapesCodesAndConditioning) {
  VqVaeConfig cfg = tiny_config();
  VqVae m(cfg);
  EXPECT_EQ(m.codebook.shape(), (Shape{64, 4}));
  Rng r(1);
  Tensor cloud = procedural_cloud(128, 1, r);
  ObjectCode c = m.encode(cloud);
  EXPECT_EQ(c.codes.shape, (Shape{8, 4}));
  EXPECT_EQ(c.features.shape(), (Shape{8, 16}));
  EXPECT_EQ(c.centres.shape(), (Shape{8, 3}));
  for (int64_t k : c.codes.data) EXPECT_TRUE(k >= 0 && k < 64);
  // Quantised features are exactly the codebook rows named by the codes.
  for (int64_t p = 0; p < 8; ++p)
    for (int64_t g = 0; g < 4; ++g)
      for (int64_t j = 0; j < 4; ++j)
        EXPECT_EQ(c.features.at({p, g * 4 + j}), m.codebook.value().at({c.codes.data[size_t(p * 4 + g)], j}));
  NormalizedCloud nc = normalize_cloud(cloud);
  EXPECT_NEAR(c.scale, nc.scale, 1e-6);
  for (int64_t p = 0; p < 8; ++p) {  // centres lie in the normalised unit ball
    float n2 = 0;
    for (int k = 0; k < 3; ++k) n2 += c.centres.at({p, k}) * c.centres.at({p, k});
    EXPECT_LE(n2, 1.f + 1e-5f);
  }
  Tensor O = c.conditioning();
  ASSERT_EQ(O.shape(), (Shape{8, 20}));
  EXPECT_EQ(O.at({3, 5}), c.features.at({3, 5}));
  EXPECT_EQ(O.at({3, 17}), c.centres.at({3, 1}));
  EXPECT_EQ(O.at({6, 19}), c.scale);
  EXPECT_EQ(m.decode(c).shape(), (Shape{128, 3}));
  EXPECT_EQ(m.reconstruct(cloud).shape(), (Shape{128, 3}));

  Tensor batch = Tensor::empty({3, 128, 3});
  for (int64_t b = 0; b < 3; ++b) batch.slice(0, b, b + 1).copy_from(normalize_cloud(procedural_cloud(128, int(b), r)).points.unsqueeze(0));
  VqLoss L = m.forward_loss(batch);
  EXPECT_EQ(L.codes.shape, (Shape{3, 8, 4}));
  EXPECT_EQ(L.reconstruction.shape(), (Shape{3, 128, 3}));
  EXPECT_EQ(L.latents.shape(), (Shape{96, 4}));
  EXPECT_NEAR(L.total.item(), L.chamfer.item() + L.codebook.item() + 0.25f * L.commitment.item(), 1e-5);
  EXPECT_NEAR(L.codebook.item(), L.commitment.item(), 1e-6) << "same distance, different gradient targets";

  // Errors: shapes, too few points, NaN, bad configs.
  EXPECT_THROW(m.encode(Tensor({128, 2})), std::invalid_argument);
  EXPECT_THROW(m.encode(procedural_cloud(10, 0, r)), std::invalid_argument);
  Tensor nan = cloud.clone();
  nan.data()[7] = std::nanf("");
  EXPECT_THROW(m.encode(nan), std::invalid_argument);
  EXPECT_THROW(m.forward_loss(cloud), std::invalid_argument);
  VqVaeConfig bad = cfg;
  bad.code_groups = 3;
  EXPECT_THROW(VqVae{bad}, std::invalid_argument);
  bad = cfg;
  bad.num_points = 4;
  EXPECT_THROW(VqVae{bad}, std::invalid_argument);
}

// Sizes a damaged or hostile checkpoint's embedded VQ-VAE config could claim are refused by the config, before the
// model allocates (a codebook of 10^12 rows, a 10^9-wide layer, 10^6 points per patch used to be allocated).
TEST(VqVae, HugeConfigsAreRefusedBeforeAllocating) {
  const nlohmann::json good = nlohmann::json::parse(VqVaeConfig().to_json());
  EXPECT_NO_THROW(VqVaeConfig::from_json(good.dump(), "ckpt"));
  for (auto [key, value] : std::vector<std::pair<std::string, nlohmann::json>>{
           {"codebook_size", int64_t(1) << 40},
           {"feature_dim", int64_t(1) << 32},
           {"encoder_mlp", {64, int64_t(1) << 30, 256}},
           {"decoder", {256, int64_t(1) << 30}},
           {"decoder", std::vector<int64_t>(1000, 64)},
           {"decoder", {65536, 65536, 65536}},
           {"points_per_patch", int64_t(1) << 40},
           {"num_points", int64_t(1) << 40},
           {"centres", int64_t(1) << 20},
           {"feature_dim", 0}}) {
    nlohmann::json j = good;
    j[key] = value;
    try {
      VqVaeConfig::from_json(j.dump(), "ckpt meta");
      ADD_FAILURE() << key << " = " << value.dump().substr(0, 40) << " accepted";
    } catch (const funco::InputError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("ckpt meta: bad VQ-VAE config")) << key;
    }
  }
}

// A config within those bounds can still ask for 1.6e9 weights (6.4 GB); a checkpoint holding none is refused before
// the model is built, not after allocating it (std::bad_alloc here, or gigabytes taken, before the fix).
TEST(VqVae, LoadRefusesAConfigLargerThanItsWeights) {
  VqVaeConfig big = tiny_config();
  big.decoder = {40000, 40000};
  Checkpoint ck;
  ck.config = big.to_json();
  const fs::path p = tmpdir() / "huge_config.ckpt";
  save_checkpoint(p, ck);
  funco::test::AddressSpaceLimit limit(size_t(512) << 20);
  funco::test::expect_input_error([&] { load_vqvae(p); }, {"huge_config.ckpt", "weights, the checkpoint holds 0"});
}

TEST(VqVae, StraightThroughGradientsReachEncoderAndCodebook) {
  VqVae m(tiny_config());
  Rng r(2);
  Tensor batch = normalize_cloud(procedural_cloud(128, 2, r)).points.unsqueeze(0);
  {
    VqLoss L = m.forward_loss(batch);
    L.chamfer.backward();  // reconstruction alone: reaches the encoder only through the straight-through path
  }
  for (auto& [name, p] : m.named_parameters()) {
    if (name == "codebook") {
      EXPECT_FALSE(p.grad().defined()) << "Chamfer must not move the codebook";
      continue;
    }
    ASSERT_TRUE(p.grad().defined()) << name;
    double s = 0;
    for (float g : p.grad().to_vector()) s += std::abs(g);
    EXPECT_GT(s, 0) << name;
  }
  m.zero_grad();
  VqLoss L = m.forward_loss(batch);
  L.codebook.backward();
  ASSERT_TRUE(m.codebook.grad().defined());
  // Only rows that were picked receive gradient.
  std::vector<bool> used(64, false);
  for (int64_t c : L.codes.data) used[size_t(c)] = true;
  for (int64_t k = 0; k < 64; ++k) {
    double s = 0;
    for (int64_t j = 0; j < 4; ++j) s += std::abs(m.codebook.grad().at({k, j}));
    EXPECT_EQ(s > 0, bool(used[size_t(k)])) << "code " << k;
  }
}

TEST(VqVae, EncodeIsInvariantToPointOrder) {
  VqVae m(tiny_config());
  Rng r(4);
  for (int kind = 0; kind < 3; ++kind) {
    Tensor cloud = procedural_cloud(128, kind, r);
    std::vector<int64_t> perm(128);
    std::iota(perm.begin(), perm.end(), 0);
    for (int64_t i = 127; i > 0; --i) std::swap(perm[size_t(i)], perm[size_t(r.randint(i + 1))]);
    Tensor shuffled = Tensor::empty({128, 3});
    for (int64_t i = 0; i < 128; ++i)
      for (int k = 0; k < 3; ++k) shuffled.data()[3 * i + k] = cloud.at({perm[size_t(i)], k});
    ObjectCode a = m.encode(cloud), b = m.encode(shuffled);
    EXPECT_EQ(a.codes.data, b.codes.data) << "kind " << kind;
    EXPECT_EQ(a.features.to_vector(), b.features.to_vector());
    EXPECT_EQ(a.centres.to_vector(), b.centres.to_vector());
    EXPECT_EQ(a.scale, b.scale);
    EXPECT_EQ(a.origin, b.origin);
  }
}

TEST(VqVae, DeadCodeRestartReseedsOnlyUnusedRows) {
  VqVae m(tiny_config());
  Tensor before = m.codebook.value().clone();
  Tensor lat = rand_uniform({10, 4}, 9, 5.f, 6.f);  // far from the initial codebook
  std::vector<int64_t> counts(64, 1);
  counts[3] = counts[40] = 0;
  Rng r(1);
  EXPECT_EQ(m.restart_dead_codes(lat, counts, r), 2);
  for (int64_t k = 0; k < 64; ++k) {
    if (k == 3 || k == 40) {
      double best = 1e9;  // within the restart noise of some latent row
      for (int64_t i = 0; i < 10; ++i) {
        double d = 0;
        for (int64_t j = 0; j < 4; ++j) d = std::max(d, double(std::abs(m.codebook.value().at({k, j}) - lat.at({i, j}))));
        best = std::min(best, d);
      }
      EXPECT_LT(best, 0.05) << k;
    } else {
      for (int64_t j = 0; j < 4; ++j) EXPECT_EQ(m.codebook.value().at({k, j}), before.at({k, j}));
    }
  }
  EXPECT_THROW(m.restart_dead_codes(lat, std::vector<int64_t>(5, 0), r), std::invalid_argument);
}

TEST(VqVae, DeterministicForASeed) {
  auto clouds = procedural_set(6, 160, 31);
  VqTrainOptions o;
  o.batch = 3;
  o.restart_every = 2;
  auto a = train_vqvae(clouds, tiny_config(), 2, 5, {}, o);
  auto b = train_vqvae(clouds, tiny_config(), 2, 5, {}, o);
  EXPECT_EQ(values(*a.model), values(*b.model));
  ASSERT_EQ(a.history.size(), 2u);
  EXPECT_EQ(a.history[1].chamfer, b.history[1].chamfer);
  EXPECT_EQ(a.history[1].steps, 4);
  std::vector<Tensor> bad = clouds;
  bad[4] = bad[4].clone();
  bad[4].data()[10] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(
      try { train_vqvae(bad, tiny_config(), 1, 5, {}, o); } catch (const std::invalid_argument& e) {
        EXPECT_THAT(e.what(), ::testing::HasSubstr("cloud 4"));
        throw;
      },
      std::invalid_argument);
  auto c = train_vqvae(clouds, tiny_config(), 2, 6, {}, o);
  EXPECT_NE(values(*a.model), values(*c.model)) << "another training seed";
  VqVaeConfig other = tiny_config();
  other.seed = 8;
  EXPECT_NE(values(VqVae(tiny_config())), values(VqVae(other))) << "another init seed";
}

// A tiny model on procedural shapes: a few hundred Adam steps bring the reconstruction Chamfer (normalised
// frame, held-out clouds, quantised path) well below that of the untrained model; codes stay in use;
// the checkpoint round trip reproduces the codes exactly.
TEST(VqVae, LearnsProceduralShapesAndRoundTripsCheckpoint) {
  auto train = procedural_set(48, 128, 101);
  // Held-out solids, each sampled twice: the Chamfer between two independent 128-point samplings of the
  // same surface is the "resampling floor" a reconstruction of that size is compared against.
  std::vector<Tensor> test;
  double floor = 0;
  Rng tr(202);
  for (int i = 0; i < 12; ++i) {
    Solid sd = random_solid(i % 3, tr);
    test.push_back(sample_surface(sd, 128, tr));
    Tensor other = sample_surface(sd, 128, tr);
    NormalizedCloud nc = VqVae::prepare(test.back());
    for (int64_t j = 0; j < 128; ++j)
      for (int k = 0; k < 3; ++k) other.data()[3 * j + k] = (other.data()[3 * j + k] - nc.origin[size_t(k)]) / nc.scale;
    floor += chamfer_distance(Var(nc.points), Var(other)).item() / 12;
  }
  VqVaeConfig cfg = tiny_config();
  VqVae m(cfg);
  const double before = evaluate_chamfer(m, test);
  VqTrainOptions o;
  o.batch = 8;
  o.lr = 3e-3f;
  o.restart_every = 30;
  std::vector<VqEpochStats> h = train_vqvae(m, train, 70, 1, {}, o);  // 420 steps
  const double after = evaluate_chamfer(m, test);
  std::printf("[ vqvae    ] held-out Chamfer: untrained %.4f, trained %.4f (resampling floor %.4f; last epoch train %.4f), "
              "codes used %lld / 64, perplexity %.1f, %.1f steps/s\n",
              before, after, floor, h.back().chamfer, (long long)h.back().codes_used, h.back().perplexity,
              double(h.back().steps) / std::accumulate(h.begin(), h.end(), 0.0, [](double s, const VqEpochStats& e) { return s + e.seconds; }));
  EXPECT_EQ(h.back().steps, 420);
  EXPECT_LT(after, 0.06) << "absolute threshold (normalised frame: objects fill the unit ball)";
  EXPECT_LT(after, 0.4 * before);
  EXPECT_LT(after, 1.3 * floor) << "about as close to its input as an independent resampling of the same surface";
  EXPECT_GE(h.back().codes_used, 16) << "most codes should stay alive";

  fs::path p = tmpdir() / "vq.ckpt";
  save_vqvae(p, m);
  auto back = load_vqvae(p);
  EXPECT_EQ(back->config().to_json(), cfg.to_json());
  for (const Tensor& c : test) {
    ObjectCode a = m.encode(c), b = back->encode(c);
    EXPECT_EQ(a.codes.data, b.codes.data);
    EXPECT_EQ(a.features.to_vector(), b.features.to_vector());
  }
  // A checkpoint of another model, and a damaged one, are rejected with the path in the message.
  {
    Checkpoint ck = load_checkpoint(p);
    ck.config = "{\"model\": \"denoiser\"}";
    save_checkpoint(tmpdir() / "other.ckpt", ck);
    try {
      load_vqvae(tmpdir() / "other.ckpt");
      ADD_FAILURE() << "expected InputError";
    } catch (const funco::InputError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("other.ckpt"));
    }
    std::string bytes;
    {
      std::ifstream f(p, std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(f), {});
    }
    bytes[bytes.size() / 2] ^= 0x5a;
    std::ofstream(tmpdir() / "damaged.ckpt", std::ios::binary) << bytes;
    EXPECT_THROW(load_vqvae(tmpdir() / "damaged.ckpt"), funco::InputError);
  }
}
