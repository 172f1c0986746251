// Modules' registry, Adam/AdamW against closed forms, LR schedule, clipping, checkpoints
// (round trip, resume, damaged files) and an end-to-end learning test.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>

#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "tests/support/gradcheck.hpp"
#include "training/checkpoint.hpp"
#include "training/optim.hpp"

using namespace funco::nn;
using namespace funco::nn::test;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {
struct TinyNet : Module {
  explicit TinyNet(Rng& r, int64_t hidden = 8) : mlp({2, hidden, 1}, r, Activation::Tanh), ln(2) {
    register_module("mlp", mlp);
    register_module("ln", ln);
    scale = register_parameter("scale", Tensor::ones({1}));
  }
  Var operator()(const Var& x) const { return mlp(ln(x)) * scale; }
  MLP mlp;
  LayerNorm ln;
  Var scale;
};

fs::path tmpdir() {
  const char* e = std::getenv("FUNCO_TEST_TMP");
  fs::path d = fs::path(e ? e : fs::temp_directory_path().string()) / "nn_tests";
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(NnModules, RegistryNamesAndCounts) {
  Rng r(1);
  TinyNet net(r);
  std::vector<std::string> names;
  for (auto& [n, p] : net.named_parameters()) names.push_back(n);
  EXPECT_EQ(names, (std::vector<std::string>{"scale", "mlp.0.weight", "mlp.0.bias", "mlp.1.weight", "mlp.1.bias",
                                             "ln.weight", "ln.bias"}));
  EXPECT_EQ(net.num_parameters(), 1 + 2 * 8 + 8 + 8 + 1 + 2 + 2);
  for (auto& p : net.parameters()) EXPECT_TRUE(p.requires_grad());
  Rng r2(1);
  TinyNet same(r2);
  EXPECT_EQ(net.parameters()[1].value().to_vector(), same.parameters()[1].value().to_vector()) << "seeded init";
}

TEST(NnOptim, AdamMatchesClosedForm) {
  for (bool decoupled : {false, true}) {
    Var w(Tensor::from({2}, {1.f, -2.f}), true);
    AdamOptions o;
    o.lr = 0.1f;
    o.weight_decay = 0.5f;
    o.decoupled = decoupled;
    Adam opt({{"w", w}}, o);
    double m[2] = {0, 0}, v[2] = {0, 0}, x[2] = {1, -2};
    for (int t = 1; t <= 3; ++t) {
      opt.zero_grad();
      sum(square(w) * 3.f).backward();  // g = 6w
      opt.step();
      for (int i = 0; i < 2; ++i) {
        double g = 6 * x[i] + (decoupled ? 0 : 0.5 * x[i]);
        m[i] = 0.9 * m[i] + 0.1 * g;
        v[i] = 0.999 * v[i] + 0.001 * g * g;
        double mh = m[i] / (1 - std::pow(0.9, t)), vh = v[i] / (1 - std::pow(0.999, t));
        if (decoupled) x[i] -= 0.1 * 0.5 * x[i];
        x[i] -= 0.1 * mh / (std::sqrt(vh) + 1e-8);
      }
      for (int i = 0; i < 2; ++i) EXPECT_NEAR(w.value().data()[i], x[i], 1e-5) << "decoupled=" << decoupled << " t=" << t;
    }
  }
}

TEST(NnOptim, StepLRAndClipping) {
  Var w(Tensor::ones({1}), true);
  AdamOptions o;
  o.lr = 1.f;
  Adam opt({{"w", w}}, o);
  StepLR sched(opt, 20, 0.8f);
  for (int e = 0; e < 45; ++e) sched.step();
  EXPECT_NEAR(opt.lr(), 0.64f, 1e-6);
  Var a(Tensor::from({2}, {0, 0}), true), b(Tensor::from({1}, {0}), true);
  (sum(a * Var(Tensor::from({2}, {3.f, 0.f}))) + sum(b * 4.f)).backward();  // grads (3, 0), (4): norm 5
  float n = clip_grad_norm({a, b}, 1.f);
  EXPECT_NEAR(n, 5.f, 1e-6);
  EXPECT_NEAR(a.grad().data()[0], 0.6f, 1e-5);
  EXPECT_NEAR(b.grad().data()[0], 0.8f, 1e-5);
  EXPECT_NEAR(clip_grad_norm({a, b}, 10.f), 1.f, 1e-5);  // below the limit: unchanged
  EXPECT_NEAR(a.grad().data()[0], 0.6f, 1e-5);
}

// Weights held at w after starting at w0: the shadow is w + (w0 − w)·Π d_t (closed form of the recursion), and the
// checkpoint round trip and the swap keep it.
TEST(NnOptim, WeightAverageMatchesTheClosedFormAndRoundTrips) {
  Rng r(3);
  TinyNet net(r);
  net.scale.mutable_value().data()[0] = 1.f;
  WeightEma ema(net.named_parameters(), 0.5f);
  net.scale.mutable_value().data()[0] = 3.f;
  double prod = 1;
  for (int t = 1; t <= 12; ++t) {
    ema.update();
    prod *= std::min(0.5, (1.0 + t) / (10.0 + t));  // ramped decay, capped at 0.5 from step 8
  }
  EXPECT_EQ(ema.steps(), 12);
  size_t scale = 0;
  while (scale < ema.params().size() && ema.params()[scale].first != "scale") ++scale;
  ASSERT_LT(scale, ema.params().size());
  EXPECT_NEAR(ema.shadows()[scale].data()[0], 3.0 - 2.0 * prod, 1e-6);
  const size_t other = scale == 0 ? 1 : 0;
  EXPECT_FLOAT_EQ(ema.shadows()[other].data()[0], ema.params()[other].second.value().data()[0]);  // unchanged weights average to themselves

  Checkpoint ck;
  save_weight_average(ck, ema);
  EXPECT_TRUE(has_weight_average(ck));
  WeightEma back(net.named_parameters(), 0.5f);
  load_weight_average(ck, back, "ema.ckpt");
  EXPECT_EQ(back.steps(), 12);
  EXPECT_EQ(back.shadows()[scale].to_vector(), ema.shadows()[scale].to_vector());
  Rng r2(4);
  TinyNet other_net(r2);
  load_model(ck, other_net, "ema.ckpt", "ema.");
  EXPECT_NEAR(other_net.scale.value().data()[0], 3.0 - 2.0 * prod, 1e-6);

  back.swap_with_weights();
  EXPECT_NEAR(net.scale.value().data()[0], 3.0 - 2.0 * prod, 1e-6);
  back.swap_with_weights();
  EXPECT_EQ(net.scale.value().data()[0], 3.f);
  try {
    load_weight_average(Checkpoint{}, back, "plain.ckpt");
    ADD_FAILURE() << "no error for a checkpoint without an average";
  } catch (const funco::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("plain.ckpt"));
    EXPECT_THAT(e.what(), HasSubstr("no weight average"));
  }
  EXPECT_THROW(WeightEma(net.named_parameters(), 1.f), std::invalid_argument);
}

TEST(NnOptim, ManualSeedIsRepeatable) {
  manual_seed(42);
  float a = global_rng().normal();
  manual_seed(42);
  EXPECT_EQ(global_rng().normal(), a);
}

TEST(NnCheckpoint, RoundTripAndResumeMatchesUninterrupted) {
  auto train = [](TinyNet& net, Adam& opt, int steps, uint64_t seed) {
    Rng data(seed);
    for (int s = 0; s < steps; ++s) {
      Tensor x = Tensor::uniform({16, 2}, data, -1, 1);
      opt.zero_grad();
      mse(net(Var(x)), Var(Tensor::zeros({16, 1}))).backward();
      opt.step();
    }
  };
  fs::path path = tmpdir() / "resume.ckpt";
  Rng r(5);
  TinyNet ref(r);
  Adam ref_opt(ref.named_parameters());
  train(ref, ref_opt, 5, 1);
  save_training_state(path, R"({"model":"tiny","hidden":8})", ref, &ref_opt);
  train(ref, ref_opt, 5, 2);

  Rng r2(99);
  TinyNet resumed(r2);  // different init: everything must come from the file
  Adam opt(resumed.named_parameters());
  Checkpoint ck = load_checkpoint(path);
  EXPECT_EQ(ck.config, R"({"model":"tiny","hidden":8})");
  load_model(ck, resumed, path.string());
  load_optimizer(ck, opt, path.string());
  EXPECT_EQ(opt.steps(), 5);
  train(resumed, opt, 5, 2);
  auto pa = ref.parameters(), pb = resumed.parameters();
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_EQ(pa[i].value().to_vector(), pb[i].value().to_vector());
}

TEST(NnCheckpoint, DamagedOrMismatchedFilesAreClearErrors) {
  fs::path path = tmpdir() / "damaged.ckpt";
  Rng r(6);
  TinyNet net(r);
  save_training_state(path, "{}", net);
  std::string bytes = funco::read_file(path);
  auto expect_error = [&](const std::string& content, const std::string& what) {
    fs::path p = tmpdir() / "bad.ckpt";
    funco::write_file_atomic(p, content);
    try {
      load_checkpoint(p);
      ADD_FAILURE() << "no error for " << what;
    } catch (const funco::InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(p.string())) << what;
      EXPECT_THAT(e.what(), HasSubstr(what));
    }
  };
  expect_error(bytes.substr(0, bytes.size() / 2), "checksum");
  expect_error(bytes.substr(0, 10), "truncated");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  expect_error(flipped, "checksum");
  std::string magic = bytes;
  magic[0] = 'X';
  expect_error(magic, "magic");
  std::string ver = bytes;
  ver[8] = 9;
  expect_error(ver, "version");
  EXPECT_THROW(load_checkpoint(tmpdir() / "missing.ckpt"), funco::InputError);
  // A tensor shape whose element count wraps around 2^64 (2^62 x 4 floats) under a recomputed checksum: refused,
  // not read as an empty tensor of that shape (whose use would run far past its buffer).
  {
    std::string body = bytes.substr(0, bytes.size() - 8);
    const size_t at = body.find("mlp.0.weight");
    ASSERT_NE(at, std::string::npos);
    const int64_t dims[2] = {int64_t(1) << 62, 4};
    std::memcpy(body.data() + at + 12 + 4, dims, sizeof dims);  // name, u32 rank, then the dims
    const uint64_t h = funco::hash64(body.data(), body.size());
    body.append(reinterpret_cast<const char*>(&h), 8);
    expect_error(body, "larger than the data section");
  }
  // A tensor that shares the bytes of another (a hostile file could list the same data many times over and have each
  // copy materialised): refused, since the tensors together hold more bytes than the data section.
  {
    std::string body = bytes.substr(0, bytes.size() - 8);
    const size_t w = body.find("mlp.0.weight"), b = body.find("mlp.0.bias");
    ASSERT_NE(w, std::string::npos);
    ASSERT_NE(b, std::string::npos);
    int64_t numel = 0;
    for (auto& [name, t] : load_checkpoint(path).tensors)
      if (name == "model.mlp.0.weight") numel = t.numel();
    ASSERT_GT(numel, 1);
    uint64_t weight_off;
    std::memcpy(&weight_off, body.data() + w + 12 + 4 + 16, 8);
    std::memcpy(body.data() + b + 10 + 4, &numel, 8);           // the bias (1 dim) as long as the weight ...
    std::memcpy(body.data() + b + 10 + 4 + 8, &weight_off, 8);  // ... on the weight's bytes
    const uint64_t h = funco::hash64(body.data(), body.size());
    body.append(reinterpret_cast<const char*>(&h), 8);
    expect_error(body, "tensors hold more bytes than the data section");
  }
  // A model of another size: the error names the file and the parameter.
  Rng r2(7);
  TinyNet bigger(r2, 16);
  Checkpoint ck = load_checkpoint(path);
  try {
    load_model(ck, bigger, path.string());
    ADD_FAILURE() << "shape mismatch accepted";
  } catch (const funco::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path.string()));
    EXPECT_THAT(e.what(), HasSubstr("mlp.0.weight"));
  }
  Adam opt(net.named_parameters());
  EXPECT_THROW(load_optimizer(ck, opt, path.string()), funco::InputError);  // saved without optimiser state
}

TEST(NnLearning, MlpFitsSmoothFunction) {
  // f(x, y) = sin(πx)·cos(πy)/2 on [−1, 1]²; target variance ≈ 0.03. Stated goal: held-out MSE < 1e-3.
  manual_seed(3);
  Rng init(11), data(12);
  MLP mlp({2, 64, 64, 1}, init, Activation::Tanh);
  AdamOptions o;
  o.lr = 3e-3f;
  Adam opt(mlp.named_parameters(), o);
  StepLR sched(opt, 500, 0.5f);
  auto batch = [](Rng& r, int64_t n, Tensor& x, Tensor& y) {
    x = Tensor::uniform({n, 2}, r, -1, 1);
    y = Tensor::empty({n, 1});
    for (int64_t i = 0; i < n; ++i)
      y.data()[i] = 0.5f * std::sin(float(M_PI) * x.data()[2 * i]) * std::cos(float(M_PI) * x.data()[2 * i + 1]);
  };
  Tensor x, y;
  for (int step = 0; step < 2000; ++step) {
    batch(data, 128, x, y);
    opt.zero_grad();
    mse(mlp(Var(x)), Var(y)).backward();
    opt.step();
    if (step % 100 == 99) sched.step();
  }
  Rng test(13);
  batch(test, 2000, x, y);
  NoGradGuard ng;
  float err = mse(mlp(Var(x)), Var(y)).item();
  EXPECT_LT(err, 1e-3f);
  RecordProperty("heldout_mse", std::to_string(err));
}

// The flat buffer of data-parallel training: the gradients in parameter order, one has-gradient flag per parameter,
// then the extra values; the sum of two ranks' buffers unpacks to the sum of their gradients (written out by hand
// here), and a parameter no rank has a gradient for stays without one.
TEST(NnOptim, GradientBufferPacksSumsAndUnpacks) {
  Var a(Tensor::from({2}, {1.f, -2.f}), true), b(Tensor::from({3}, {0.5f, 1.f, 2.f}), true), c(Tensor::from({1}, {4.f}), true);
  NamedParams params{{"a", a}, {"b", b}, {"c", c}};
  sum(square(a) * 3.f + 0.f).backward();  // rank 0: grad a = 6a, b and c none
  std::vector<float> r0 = pack_gradients(params, {1.5f});
  EXPECT_EQ(r0, (std::vector<float>{6.f, -12.f, 0.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 1.5f}));
  for (auto& [n, p] : params) p.zero_grad();
  (sum(a) + sum(b * b)).backward();  // rank 1: grad a = 1, grad b = 2b
  std::vector<float> r1 = pack_gradients(params, {2.f});
  std::vector<float> total(r0.size());
  for (size_t i = 0; i < r0.size(); ++i) total[i] = r0[i] + r1[i];
  for (auto& [n, p] : params) p.zero_grad();
  std::vector<float> extra = unpack_gradients(params, total, 1);
  EXPECT_EQ(extra, std::vector<float>{3.5f});
  ASSERT_TRUE(a.grad().defined() && b.grad().defined());
  EXPECT_FALSE(c.grad().defined()) << "no rank had a gradient for c: Adam skips it, as in one process";
  EXPECT_FLOAT_EQ(a.grad().data()[0], 7.f);
  EXPECT_FLOAT_EQ(a.grad().data()[1], -11.f);
  for (int i = 0; i < 3; ++i) EXPECT_FLOAT_EQ(b.grad().data()[i], 2.f * b.value().data()[i]);
  EXPECT_THROW(unpack_gradients(params, total, 2), std::invalid_argument);
}
