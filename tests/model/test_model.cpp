// The FunCo model: configs, geometry conventions against forward kinematics, masking of absent slots,
// a finite-difference check of the whole training loss, the schedule and the checkpoint.
#include <cmath>
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "models/funco/checkpoint.hpp"
#include "models/funco/diffusion.hpp"
#include "models/nn/kernels.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "tests/model/model_fixture.hpp"
#include "tests/support/gradcheck.hpp"
#include "tests/support/support.hpp"

using namespace funco;
using namespace funco::model;
using funco::model::fixture::HandFixture;
namespace fixture = funco::model::fixture;

namespace {

LossRow make_row(const HandFixture& f, const ObjectInput& o, int k, int64_t t, double shift = 0) {
  auto [T, q] = fixture::centred_grasp(f, shift);
  FkWorkspace ws(f.hand.model);
  GraspTarget g = grasp_target(f.hand.model, f.hand.functional, T, q, ws);
  LossRow r;
  r.reference = k, r.t = t;
  target_to_x0(g, f.tensors, k, o.scale, r.x0.data());
  return r;
}

}  // namespace

TEST(ModelConfig, PresetsRoundTripAndBadFilesNameThemselves) {
  for (const char* n : {"paper", "cpu", "tiny"}) {
    FuncoConfig c = FuncoConfig::resolve(n);
    EXPECT_EQ(c.name, n);
    FuncoConfig d = FuncoConfig::from_json(c.to_json(), "x");
    EXPECT_EQ(d.to_json(), c.to_json());
  }
  {  // differences() keeps the fields of the given parts, in declaration order; weights need architecture + schedule
    using P = ConfigPart;
    FuncoConfig a = cpu_config(), b = a;
    b.lr = 5e-4f, b.lambda_p = 3.f, b.node_dim = 128, b.beta_end = 0.03f, b.noise_scale = 0.5f;
    EXPECT_EQ(a.differences(b, {P::architecture, P::schedule}), (std::vector<std::string>{"node_dim", "beta_end"}));
    EXPECT_EQ(a.weight_differences(b), a.differences(b, {P::architecture, P::schedule}));
    EXPECT_EQ(a.differences(b, {P::sampling, P::loss, P::training}), (std::vector<std::string>{"noise_scale", "lambda_p", "lr"}));
    EXPECT_TRUE(a.differences(a, {P::architecture, P::schedule, P::sampling, P::loss, P::training}).empty());
  }
  fs::path dir = make_temp_dir("model_config");
  {
    std::ofstream(dir / "bad.json") << "{\"node_dim\": 7, \"heads\": 2}";
    std::ofstream(dir / "broken.json") << "{\"node_dim\": ";
    std::ofstream(dir / "unknown.json") << "{\"nodes\": 64}";
    std::ofstream(dir / "ok.json") << "{\"name\": \"tiny\", \"units\": 3}";
  }
  funco::test::expect_input_error([&] { FuncoConfig::resolve((dir / "bad.json").string()); }, {"bad.json", "node_dim"});
  funco::test::expect_input_error([&] { FuncoConfig::resolve((dir / "broken.json").string()); }, {"broken.json"});
  funco::test::expect_input_error([&] { FuncoConfig::resolve((dir / "unknown.json").string()); }, {"unknown.json", "nodes"});
  funco::test::expect_input_error([&] { FuncoConfig::resolve((dir / "missing.json").string()); }, {"missing.json"});
  FuncoConfig ok = FuncoConfig::resolve((dir / "ok.json").string());
  EXPECT_EQ(ok.units, 3);
  EXPECT_EQ(ok.node_dim, tiny_config().node_dim);
}

TEST(ModelConfig, BaseChainsOverrideInOrderAndCyclesFail) {
  fs::path dir = make_temp_dir("model_config_base");
  fs::create_directories(dir / "sub");
  {
    std::ofstream(dir / "low.json") << "{\"base\": \"tiny\", \"lr\": 0.00005, \"lambda_p\": 3.0}";
    std::ofstream(dir / "sub" / "heavy.json") << "{\"base\": \"../low.json\", \"lambda_c\": 10.0}";
    std::ofstream(dir / "a.json") << "{\"base\": \"b.json\"}";
    std::ofstream(dir / "b.json") << "{\"base\": \"a.json\"}";
    std::ofstream(dir / "gone.json") << "{\"base\": \"nowhere.json\"}";
    std::ofstream(dir / "badbase.json") << "{\"base\": 3}";
    std::ofstream(dir / "badchild.json") << "{\"base\": \"low.json\", \"lamda_c\": 1}";
  }
  FuncoConfig heavy = FuncoConfig::resolve((dir / "sub" / "heavy.json").string());
  FuncoConfig expect = tiny_config();  // the same values written flat
  expect.lr = 5e-5f, expect.lambda_p = 3.f, expect.lambda_c = 10.f;
  EXPECT_EQ(heavy.to_json(), expect.to_json());
  funco::test::expect_input_error([&] { FuncoConfig::resolve((dir / "a.json").string()); }, {"a.json", "cycle"});
  funco::test::expect_input_error([&] { FuncoConfig::resolve((dir / "gone.json").string()); }, {"nowhere.json"});
  funco::test::expect_input_error([&] { FuncoConfig::resolve((dir / "badbase.json").string()); }, {"badbase.json", "base"});
  funco::test::expect_input_error([&] { FuncoConfig::resolve((dir / "badchild.json").string()); },
                                  {"badchild.json", "lamda_c"});
  for (auto& e : fs::directory_iterator(fs::path(FUNCO_SOURCE_DIR) / "configs"))  // the committed ones resolve
    EXPECT_NO_THROW(FuncoConfig::resolve(e.path().string())) << e.path();
  // "base" is a file-level key: config text from elsewhere (a checkpoint's) cannot carry one
  funco::test::expect_input_error([&] { FuncoConfig::from_json("{\"base\": \"cpu\"}", "meta"); }, {"meta", "base"});
  // Sizes a damaged or hostile checkpoint could claim are refused before anything is allocated.
  for (const char* bad : {"{\"node_dim\": 1048576, \"heads\": 4}", "{\"T\": 10000000000, \"ddim_steps\": 20}", "{\"units\": 100000}",
                          "{\"node_dim\": 8192, \"units\": 256, \"heads\": 4}", "{\"pointnet\": [64, 100000000]}"})
    funco::test::expect_input_error([&] { FuncoConfig::from_json(bad, "ckpt meta"); }, {"ckpt meta", "model config: "});
}

TEST(ModelConfig, ParameterCounts) {
  for (const char* n : {"paper", "cpu", "tiny"}) {
    FuncoModel m(FuncoConfig::resolve(n));
    std::printf("[ parameters ] %-5s %10lld (%.3f M)\n", n, (long long)m.num_parameters(), m.num_parameters() / 1e6);
    EXPECT_GT(m.num_parameters(), 0);
  }
  FuncoModel paper(paper_config());
  EXPECT_GT(paper.num_parameters(), 8'000'000);  // paper: 13.041 M trainable (see docs/model.md for the difference)
  EXPECT_LT(paper.num_parameters(), 16'000'000);
}

// weight_count() is what a checkpoint's tensors are checked against before the model is built: it must stay a lower
// bound of the parameters the constructor makes (else good checkpoints are refused), and close to them (else the
// check lets a file claim far more than it holds).
TEST(ModelConfig, WeightCountIsATightLowerBoundOfTheParameters) {
  for (const char* n : {"paper", "cpu", "tiny"}) {
    const FuncoConfig c = FuncoConfig::resolve(n);
    const double params = double(FuncoModel(c).num_parameters());
    EXPECT_LE(c.weight_count(), params) << n;
    EXPECT_GE(c.weight_count(), 0.9 * params) << n;
  }
  FuncoConfig wide = tiny_config();
  wide.node_dim = 64, wide.units = 3, wide.ffn_mult = 3, wide.mp_layers = 2, wide.heads = 4, wide.pointnet = {8, 32, 16};
  EXPECT_LE(wide.weight_count(), double(FuncoModel(wide).num_parameters()));
  EXPECT_GE(wide.weight_count(), 0.9 * double(FuncoModel(wide).num_parameters()));
}

// Each bound names its field, value and range; the presets lie well inside them.
TEST(ModelConfig, OutOfRangeFieldsAreNamedWithTheirBounds) {
  const std::pair<const char*, const char*> bad[] = {
      {"{\"node_dim\": 1000000, \"heads\": 4}", "node_dim 1000000 is outside [1, 4096]"},
      {"{\"T\": 1000000000}", "T 1000000000 is outside [2, 100000]"},
      {"{\"units\": 65}", "units 65 is outside [1, 64]"},
      {"{\"pointnet\": [64, 100000000]}", "pointnet width 100000000 is outside [1, 8192]"},
      {"{\"batch\": 60000, \"timesteps_per_grasp\": 1000}", "batch x timesteps_per_grasp 60000000 is outside"},
      {"{\"surface_points\": 1e7}", "surface_points"},
      {"{\"node_dim\": 2048, \"units\": 8, \"ffn_mult\": 4, \"heads\": 4}", "is more than 2e8"},
      // integers given as floats: 1e30 would be converted with undefined behaviour, 2.5 truncated
      {"{\"units\": 1e30}", "units 1e+30 is not an integer"},
      {"{\"units\": 2.5}", "units 2.5 is not an integer"},
      {"{\"pointnet\": [64, 1e300]}", "pointnet 1e+300 is not an integer"},
      {"{\"lr\": 1e300}", "lr 1e+300 is beyond float's range"}};
  for (auto [json, message] : bad)
    funco::test::expect_input_error([&] { FuncoConfig::from_json(json, "cfg.json"); }, {"cfg.json", message});
  for (const char* n : {"paper", "cpu", "tiny"}) EXPECT_NO_THROW(FuncoConfig::resolve(n).validate()) << n;
}

// compose_poses + parts_to_object on the x0 of a grasp put the part points where forward kinematics does.
TEST(ModelGeometry, StateComposesBackToForwardKinematics) {
  HandFixture f;
  auto obj = fixture::make_sphere(0.05f, 25, 68, 3);
  FuncoConfig cfg = tiny_config();
  HandInput h = make_hand_input(f.tensors, cfg);
  for (int k : {0, 3}) {
    LossRow r = make_row(f, obj->input, k, 0);
    Tensor x = Tensor::from({1, kSlots, 6}, std::vector<float>(r.x0.begin(), r.x0.end()));
    Tensor ref = h.ref.slice(0, k, k + 1).contiguous();
    Tensor scale = Tensor::full({1}, obj->input.scale), mirror = Tensor::full({1}, h.right_handed ? -1.f : 1.f);
    Var pts = parts_to_object(compose_poses(Var(x), ref, scale), Var(h.surface.unsqueeze(0)), mirror);
    auto [T, q] = fixture::centred_grasp(f);
    FkWorkspace ws(f.hand.model);
    forward_kinematics(f.hand.model, T, q, ws);
    const int64_t Q = h.surface.size(1);
    double worst = 0;
    int checked = 0;
    for (int s = 0; s < kSlots; ++s) {
      int pi = f.hand.functional.slot_part[s];
      if (pi < 0) continue;
      const FunctionalPart& part = f.hand.functional.parts[size_t(pi)];
      Pose world = ws.link[size_t(part.frame_link)] * part.local;
      for (int64_t qq = 0; qq < Q; ++qq) {
        Eigen::Vector3d expect = world * part.cloud[size_t(qq * int64_t(part.cloud.size()) / Q)];
        for (int a = 0; a < 3; ++a) worst = std::max(worst, std::abs(pts.value().at({0, s * Q + qq, a}) - expect[a]));
        ++checked;
      }
    }
    EXPECT_GT(checked, 100);
    EXPECT_LT(worst, 2e-5) << "reference " << k;
  }
}

// Absent slots (the procedural hand fills 20 of 25) never influence the valid outputs, and their outputs are 0.
TEST(ModelMasks, AbsentSlotsChangeNothing) {
  HandFixture f;
  FuncoConfig cfg = tiny_config();
  FuncoModel model(cfg);
  auto obj = fixture::make_sphere(0.05f, 25, cfg.object_dim, 3);
  HandInput h = make_hand_input(f.tensors, cfg);
  std::vector<int> absent;
  for (int s = 0; s < kSlots; ++s)
    if (!h.valid.data()[s]) absent.push_back(s);
  ASSERT_GE(absent.size(), 2u);
  std::vector<RowSpec> rows = {{0, 1, obj->input.conditioning, obj->input.centres, obj->input.scale},
                               {0, 2, obj->input.conditioning, obj->input.centres, obj->input.scale}};
  nn::Rng rng(5);
  Tensor x = Tensor::randn({2, kSlots, 6}, rng);
  std::vector<int64_t> t = {10, 700};
  nn::NoGradGuard ng;
  Tensor base = model.denoise(Var(x), t, model.condition({&h}, rows)).value();

  // Perturb every input of the absent slots: state, clouds, attributes, references; swap two absent slots' states.
  HandInput h2 = h;
  h2.cloud = h.cloud.clone(), h2.attributes = h.attributes.clone(), h2.ref = h.ref.clone();
  Tensor x2 = x.clone();
  for (int s : absent) {
    for (int64_t i = 0; i < h2.cloud.size(1) * 4; ++i) h2.cloud.data()[s * h2.cloud.size(1) * 4 + i] = rng.normal();
    for (int a = 0; a < kNodeAttr; ++a) h2.attributes.data()[s * kNodeAttr + a] = rng.normal();
    for (int k = 0; k < h2.references; ++k)
      for (int c = 0; c < 6; ++c) h2.ref.data()[(k * kSlots + s) * 6 + c] = rng.normal();
    for (int b = 0; b < 2; ++b)
      for (int c = 0; c < 6; ++c) x2.data()[(b * kSlots + s) * 6 + c] = 3 * rng.normal();
  }
  for (int c = 0; c < 6; ++c) std::swap(x2.data()[absent[0] * 6 + c], x2.data()[absent[1] * 6 + c]);
  Tensor pert = model.denoise(Var(x2), t, model.condition({&h2}, rows)).value();
  double worst = 0, valid_mag = 0;
  for (int b = 0; b < 2; ++b)
    for (int s = 0; s < kSlots; ++s)
      for (int c = 0; c < 6; ++c) {
        float a = base.at({b, s, c}), p = pert.at({b, s, c});
        if (h.valid.data()[s]) {
          worst = std::max(worst, double(std::abs(a - p)));
          valid_mag = std::max(valid_mag, double(std::abs(a)));
        } else {
          EXPECT_EQ(a, 0.f);
          EXPECT_EQ(p, 0.f);
        }
      }
  EXPECT_LT(worst, 1e-5);
  EXPECT_GT(valid_mag, 1e-3);  // the valid outputs are not trivially zero
  // ...while a valid slot's state does change them.
  Tensor x3 = x.clone();
  x3.data()[1 * 6] += 0.5f;
  Tensor moved = model.denoise(Var(x3), t, model.condition({&h}, rows)).value();
  EXPECT_GT(std::abs(moved.at({0, 2, 0}) - base.at({0, 2, 0})) + std::abs(moved.at({0, 0, 0}) - base.at({0, 0, 0})), 1e-6);
}

// The complete training loss (four L_d blocks + penetration + contact) of the tiny model against central
// differences, with respect to the state embedding (upstream of every unit) and the output head.
TEST(ModelGradients, FullTrainingLossMatchesFiniteDifferences) {
  nn::set_num_threads(1);
  HandFixture f;
  FuncoConfig cfg = tiny_config();
  cfg.lambda_p = 1, cfg.lambda_c = 1;
  cfg.contact_threshold = 0.03f;  // make sure some parts count as contacts
  FuncoModel model(cfg);
  Schedule sched(cfg);
  auto obj = fixture::make_sphere(0.05f, 25, cfg.object_dim, 3);
  HandInput h = make_hand_input(f.tensors, cfg);
  std::vector<LossRow> rows = {make_row(f, obj->input, 0, 3), make_row(f, obj->input, 2, 40, 0.01)};
  nn::Rng rng(9);
  Tensor eps = Tensor::randn({2, kSlots, 6}, rng);
  {
    LossTerms L = diffusion_loss(model, sched, {&h}, {&obj->input}, rows, eps);
    ASSERT_TRUE(L.penetration.defined() && L.contact.defined());
    EXPECT_GT(L.penetration.item(), 0) << "the centred grasp penetrates the sphere";
    EXPECT_GT(L.contact.item(), 0);
    Tensor c = contact_parts(model, {&h}, {&obj->input}, rows);
    float n = 0;
    for (int64_t i = 0; i < c.numel(); ++i) n += c.data()[i];
    EXPECT_GT(n, 0);
  }
  Var w0 = model.x_embed->weight, w1 = model.head->weight;
  auto loss = [&](const std::vector<Var>& in) {
    model.x_embed->weight = in[0];
    model.head->weight = in[1];
    return diffusion_loss(model, sched, {&h}, {&obj->input}, rows, eps).total;
  };
  nn::test::GradCheckOptions opt;
  opt.eps = 2e-3f;
  opt.atol = 3e-3;
  opt.rtol = 3e-2;
  EXPECT_GRADCHECK("funco training loss", loss, {w0.value().clone(), w1.value().clone()}, opt);
  model.x_embed->weight = w0, model.head->weight = w1;
}

TEST(ModelDiffusion, LinearScheduleAndDdimTimesteps) {
  FuncoConfig cfg = cpu_config();
  Schedule s(cfg);
  ASSERT_EQ(s.T(), 1000);
  EXPECT_NEAR(s.beta.front(), 1e-4, 1e-9);
  EXPECT_NEAR(s.beta.back(), 0.02, 1e-9);
  double ab = 1;
  for (int t = 0; t < 1000; ++t) ab *= 1 - (1e-4 + (0.02 - 1e-4) * t / 999.0);
  EXPECT_NEAR(s.alpha_bar.back() / ab, 1.0, 1e-5);  // β stored from float config values
  EXPECT_LT(s.alpha_bar.back(), 1e-4);
  auto ts = ddim_timesteps(1000, 20);
  ASSERT_EQ(ts.size(), 20u);
  EXPECT_EQ(ts.front(), 999);
  EXPECT_EQ(ts[1], 949);
  EXPECT_EQ(ts.back(), 49);
}

TEST(ModelCheckpoint, RoundTripAndTruncation) {
  FuncoConfig cfg = tiny_config();
  FuncoModel model(cfg);
  nn::VqVaeConfig vc;
  vc.seed = 4;
  nn::VqVae vq(vc);
  fs::path dir = make_temp_dir("model_ckpt");
  save_funco_checkpoint(dir / "m.ckpt", model, vq, nullptr, {{"epoch", 3}});
  LoadedFunco l = load_funco_checkpoint(dir / "m.ckpt");
  EXPECT_EQ(l.config.to_json(), cfg.to_json());
  EXPECT_EQ(l.meta["epoch"], 3);
  auto a = model.named_parameters(), b = l.model->named_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].second.value().to_vector(), b[i].second.value().to_vector()) << a[i].first;
  EXPECT_EQ(vq.codebook.value().to_vector(), l.vqvae->codebook.value().to_vector());
  std::string bytes = read_file(dir / "m.ckpt");
  write_file_atomic(dir / "cut.ckpt", bytes.substr(0, bytes.size() / 2));
  funco::test::expect_input_error([&] { load_funco_checkpoint(dir / "cut.ckpt"); }, {"cut.ckpt"});
  nn::save_checkpoint(dir / "other.ckpt", nn::Checkpoint{"{}", {}});
  funco::test::expect_input_error([&] { load_funco_checkpoint(dir / "other.ckpt"); }, {"other.ckpt", "not a FunCo"});
}

// The embedded encoder's config is checked against its stored weights before the encoder is built: a config within
// its bounds can ask for 1.6e9 weights (6.4 GB; std::bad_alloc under the limit before the check).
TEST(ModelCheckpoint, AnEmbeddedVqVaeConfigLargerThanItsWeightsIsRefusedBeforeBuilding) {
  FuncoModel model(tiny_config());
  nn::VqVaeConfig vc;
  nn::VqVae vq(vc);
  fs::path dir = make_temp_dir("model_ckpt_big_vq");
  save_funco_checkpoint(dir / "m.ckpt", model, vq, nullptr, {});
  nn::Checkpoint ck = nn::load_checkpoint(dir / "m.ckpt");
  nlohmann::json j = nlohmann::json::parse(ck.config);
  j["vqvae"]["decoder"] = {40000, 40000};
  ck.config = j.dump();
  nn::save_checkpoint(dir / "big_vq.ckpt", ck);
  funco::test::AddressSpaceLimit limit(size_t(512) << 20);
  funco::test::expect_input_error([&] { load_funco_checkpoint(dir / "big_vq.ckpt"); },
                                  {"big_vq.ckpt (embedded VQ-VAE)", "weights, the checkpoint holds"});
}

// A FunCo checkpoint whose config claims a huge model is refused by the field, or by its weights against the
// tensors the file holds, before the model is built: node_dim 1024 x 6 units is within every field's bound but
// asks for 1.65e8 weights (661 MB; std::bad_alloc under the 256 MB limit without the check).
TEST(ModelCheckpoint, AConfigLargerThanItsWeightsIsRefusedBeforeBuilding) {
  FuncoModel model(tiny_config());
  nn::VqVae vq(nn::VqVaeConfig{});
  fs::path dir = make_temp_dir("model_ckpt_big");
  save_funco_checkpoint(dir / "m.ckpt", model, vq, nullptr, {});
  const nn::Checkpoint ck = nn::load_checkpoint(dir / "m.ckpt");
  auto edited = [&](const std::string& name, const nlohmann::json& fields) {
    nn::Checkpoint e = ck;
    nlohmann::json j = nlohmann::json::parse(e.config);
    for (auto& [k, v] : fields.items()) j["funco"][k] = v;
    e.config = j.dump();
    nn::save_checkpoint(dir / name, e);
    return dir / name;
  };
  const fs::path wide = edited("wide.ckpt", {{"node_dim", 1000000}});
  const fs::path steps = edited("steps.ckpt", {{"T", 1000000000}});
  const fs::path big = edited("big.ckpt", {{"node_dim", 1024}, {"units", 6}, {"ffn_mult", 4}, {"heads", 4}});
  funco::test::AddressSpaceLimit limit(size_t(256) << 20);
  funco::test::expect_input_error([&] { load_funco_checkpoint(wide); }, {"wide.ckpt", "node_dim 1000000 is outside"});
  funco::test::expect_input_error([&] { load_funco_checkpoint(steps); }, {"steps.ckpt", "T 1000000000 is outside"});
  funco::test::expect_input_error([&] { load_funco_checkpoint(big); },
                                  {"big.ckpt", "node_dim 1024", "units 6", "needs at least 165296408 weights, the checkpoint holds"});
}

TEST(ModelCheckpoint, AverageIsTheElementwiseMean) {
  FuncoConfig cfg = tiny_config();
  FuncoModel a(cfg), b(cfg);
  auto pa = a.named_parameters(), pb = b.named_parameters();
  for (size_t i = 0; i < pb.size(); ++i) {  // b = 3·a + 1, so the mean is 2·a + 0.5
    const float* s = pa[i].second.value().data();
    float* d = pb[i].second.mutable_value().data();
    for (int64_t e = 0; e < pa[i].second.value().numel(); ++e) d[e] = 3 * s[e] + 1;
  }
  nn::VqVaeConfig vc;
  vc.seed = 4;
  nn::VqVae vq(vc), other_vq(nn::VqVaeConfig{});
  fs::path dir = make_temp_dir("model_avg");
  save_funco_checkpoint(dir / "a.ckpt", a, vq);
  save_funco_checkpoint(dir / "b.ckpt", b, vq);
  LoadedFunco m = average_funco_checkpoints({dir / "a.ckpt", dir / "b.ckpt"});
  auto pm = m.model->named_parameters();
  ASSERT_EQ(pm.size(), pa.size());
  for (size_t i = 0; i < pm.size(); ++i)
    for (int64_t e = 0; e < pa[i].second.value().numel(); ++e)
      ASSERT_NEAR(pm[i].second.value().data()[e], 2 * pa[i].second.value().data()[e] + 0.5f, 1e-6f) << pm[i].first;
  EXPECT_EQ(m.meta.at("averaged").size(), 2u);

  FuncoConfig wide = cfg;
  wide.node_dim = 32;
  save_funco_checkpoint(dir / "wide.ckpt", FuncoModel(wide), vq);
  save_funco_checkpoint(dir / "other_vq.ckpt", b, other_vq);
  funco::test::expect_input_error([&] { average_funco_checkpoints({dir / "a.ckpt", dir / "wide.ckpt"}); }, {"wide.ckpt", "node_dim"});
  funco::test::expect_input_error([&] { average_funco_checkpoints({dir / "a.ckpt", dir / "other_vq.ckpt"}); }, {"other_vq.ckpt", "VQ-VAE"});
}

// The hand representation (the --no-fpa/--no-cfa ablations) round-trips; a checkpoint without the field (written
// before it existed) is FunCo's own, fpa = cfa = on; a malformed one is refused naming the file; checkpoints of
// different representations are not averaged.
TEST(ModelCheckpoint, RepresentationRoundTripsAndIsOnWithoutTheField) {
  FuncoModel model(tiny_config());
  nn::VqVae vq(nn::VqVaeConfig{});
  fs::path dir = make_temp_dir("model_ckpt_representation");
  const Representation nofpa{.fpa = false, .cfa = true};
  save_funco_checkpoint(dir / "nofpa.ckpt", model, vq, nullptr, {}, nullptr, nofpa);
  EXPECT_EQ(load_funco_checkpoint(dir / "nofpa.ckpt").representation, nofpa);
  nn::Checkpoint ck = nn::load_checkpoint(dir / "nofpa.ckpt");
  nlohmann::json j = nlohmann::json::parse(ck.config);
  EXPECT_EQ(j.at("representation"), (nlohmann::json{{"fpa", false}, {"cfa", true}}));
  j.erase("representation");
  ck.config = j.dump();
  nn::save_checkpoint(dir / "old.ckpt", ck);
  EXPECT_EQ(load_funco_checkpoint(dir / "old.ckpt").representation, Representation{});
  j["representation"] = {{"fpa", "no"}, {"cfa", true}};
  ck.config = j.dump();
  nn::save_checkpoint(dir / "bad.ckpt", ck);
  funco::test::expect_input_error([&] { load_funco_checkpoint(dir / "bad.ckpt"); }, {"bad.ckpt", "representation.fpa"});
  funco::test::expect_input_error([&] { average_funco_checkpoints({dir / "old.ckpt", dir / "nofpa.ckpt"}); },
                                  {"nofpa.ckpt", "fpa=off, cfa=on", "old.ckpt with fpa=on, cfa=on"});
  EXPECT_EQ(average_funco_checkpoints({dir / "nofpa.ckpt", dir / "nofpa.ckpt"}).representation, nofpa);
  funco::test::expect_input_error(
      [&] { require_representation(dir / "nofpa.ckpt", nofpa, {.fpa = true, .cfa = false}, "advice"); },
      {"nofpa.ckpt: the checkpoint was trained with fpa=off, cfa=on; --no-cfa asks for fpa=on, cfa=off; advice"});
  EXPECT_EQ((Representation{.fpa = false, .cfa = false}).flags(), "--no-fpa --no-cfa");
}

// Data-parallel training (docs/scaling.md): shards of one batch, each normalised by the whole batch's counts
// (loss_scale), give losses and gradients that sum to the whole batch's; loss_scale's counts are masked_mse's own
// (one shard that is the whole batch gives the plain loss); two hands with different valid slots.
TEST(ModelLoss, ShardsNormalisedByTheWholeBatchSumToItsLossAndGradient) {
  nn::set_num_threads(1);
  HandFixture f;
  FuncoConfig cfg = tiny_config();
  cfg.lambda_p = 1, cfg.lambda_c = 1;
  cfg.contact_threshold = 0.03f;
  FuncoModel model(cfg);
  Schedule sched(cfg);
  auto obj = fixture::make_sphere(0.05f, 25, cfg.object_dim, 3);
  HandInput h = make_hand_input(f.tensors, cfg), h2 = h;
  h2.valid = h.valid.clone();
  for (int64_t s = kSlots - 4; s < kSlots; ++s) h2.valid.data()[s] = 0;  // a hand with fewer parts
  const std::vector<const HandInput*> hands{&h, &h2};
  std::vector<LossRow> rows;
  for (int i = 0; i < 6; ++i) {
    LossRow r = make_row(f, obj->input, i % 4, 50 + 90 * i, 0.004 * i);
    r.hand = i % 3 == 2 ? 1 : 0;
    rows.push_back(r);
  }
  nn::Rng rng(4);
  Tensor eps = Tensor::randn({6, kSlots, 6}, rng);
  const LossScale whole = loss_scale(hands, rows);
  double expect_count = 0;  // independent: the valid slots' channels of every row
  for (auto& r : rows)
    for (int64_t s = 1; s < kSlots; ++s) expect_count += 3 * hands[size_t(r.hand)]->valid.data()[s];
  EXPECT_EQ(whole.count[2], expect_count);
  EXPECT_EQ(whole.count[0], 3.0 * 6);
  EXPECT_EQ(whole.rows, 6);

  auto params = model.named_parameters();
  auto grads = [&] {
    std::vector<std::vector<float>> g;
    for (auto& [n, p] : params) {
      std::vector<float> v(size_t(p.numel()), 0.f);
      if (p.grad().defined()) {
        Tensor c = p.grad().contiguous();
        std::copy_n(c.data(), c.numel(), v.data());
      }
      g.push_back(v);
    }
    return g;
  };
  for (auto& [n, p] : params) p.zero_grad();
  LossTerms full = diffusion_loss(model, sched, hands, {&obj->input}, rows, eps);
  ASSERT_TRUE(full.penetration.defined() && full.contact.defined());
  full.total.backward();
  const auto g_full = grads();
  {
    for (auto& [n, p] : params) p.zero_grad();
    LossTerms same = diffusion_loss(model, sched, hands, {&obj->input}, rows, eps, &whole);
    EXPECT_NEAR(same.total.item(), full.total.item(), 1e-6 * std::abs(full.total.item()));
    EXPECT_NEAR(same.other_t.item(), full.other_t.item(), 1e-6 * std::abs(full.other_t.item()));
  }
  for (auto& [n, p] : params) p.zero_grad();
  double total = 0, contact = 0, other_r = 0;
  for (auto [a, b] : {std::pair<int64_t, int64_t>{0, 2}, {2, 6}}) {  // gradients accumulate over the two shards
    std::vector<LossRow> part(rows.begin() + a, rows.begin() + b);
    LossTerms L = diffusion_loss(model, sched, hands, {&obj->input}, part, eps.slice(0, a, b).contiguous(), &whole);
    L.total.backward();
    total += L.total.item(), contact += L.contact.item(), other_r += L.other_r.item();
  }
  EXPECT_NEAR(total, full.total.item(), 1e-5 * std::abs(full.total.item()));
  EXPECT_NEAR(contact, full.contact.item(), 1e-5 * std::abs(full.contact.item()));
  EXPECT_NEAR(other_r, full.other_r.item(), 1e-5 * std::abs(full.other_r.item()));
  const auto g_sum = grads();
  double worst = 0, norm = 0;
  for (size_t i = 0; i < g_full.size(); ++i)
    for (size_t j = 0; j < g_full[i].size(); ++j) {
      worst = std::max(worst, double(std::abs(g_full[i][j] - g_sum[i][j])));
      norm = std::max(norm, double(std::abs(g_full[i][j])));
    }
  EXPECT_GT(norm, 1e-4);
  EXPECT_LT(worst, 1e-5 * norm);
}
