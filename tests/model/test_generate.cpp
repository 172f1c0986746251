// Generation: the x0 → IK realisation recovers a known grasp, and the tiny model, overfitted on ONE grasp,
// generates it back through the full path (VQ-VAE encoding, 20-step stochastic DDIM, IK).
#include <algorithm>
#include <cmath>
#include <numeric>
#include <cstdio>

#include <gtest/gtest.h>

#include "models/funco/generator.hpp"
#include "models/funco/object_input.hpp"
#include "tests/model/model_fixture.hpp"
#include "models/nn/kernels.hpp"
#include "training/optim.hpp"

using namespace funco;
using namespace funco::model;
namespace fixture = funco::model::fixture;

namespace {


// Positions of every part's frame origin for (T, q).
std::vector<Eigen::Vector3d> part_origins(const LoadedHand& h, const Pose& T, const Eigen::VectorXd& q) {
  FkWorkspace ws(h.model);
  forward_kinematics(h.model, T, q, ws);
  std::vector<Eigen::Vector3d> out;
  for (auto& p : h.functional.parts) out.push_back(ws.link[size_t(p.frame_link)] * p.local.t);
  return out;
}

double worst_distance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double w = 0;
  for (size_t i = 0; i < a.size(); ++i) w = std::max(w, (a[i] - b[i]).norm());
  return w;
}

}  // namespace

TEST(Generate, RealisationRecoversAKnownGrasp) {
  fixture::HandFixture f;
  PartRealiser realiser(f.hand.model, f.hand.functional, f.tensors);
  auto [T, q] = fixture::centred_grasp(f);
  FkWorkspace ws(f.hand.model);
  GraspTarget g = grasp_target(f.hand.model, f.hand.functional, T, q, ws);
  std::vector<double> all_rms;
  for (int k = 0; k < f.tensors.references; ++k) {
    std::array<float, kSlots * kStateDim> x0;
    target_to_x0(g, f.tensors, k, 0.05, x0.data());
    double rms = 1;
    grasps::GraspRecord r = realiser.realise(x0.data(), k, 0.05, &rms);
    all_rms.push_back(rms);
    EXPECT_LT(rms, 1e-3) << "reference " << k;
    EXPECT_LT(worst_distance(part_origins(f.hand, Pose::from(r.T_w), r.q), part_origins(f.hand, T, q)), 2e-3);
    EXPECT_EQ(r.method, "funco");
  }
  const IkFitSummary fit = summarise_ik_fit(all_rms);
  EXPECT_NEAR(fit.mean, std::accumulate(all_rms.begin(), all_rms.end(), 0.0) / double(all_rms.size()), 1e-15);
  EXPECT_EQ(fit.max, *std::max_element(all_rms.begin(), all_rms.end()));
  EXPECT_EQ(summarise_ik_fit({}).mean, 0.0);
}

TEST(Generate, TinyModelOverfitsOneGraspAndGeneratesItBack) {
  nn::set_num_threads(1);  // tiny shapes: parallel regions only cost time (and much more on a busy machine)
  fixture::HandFixture f;
  FuncoConfig cfg = tiny_config();
  cfg.node_dim = 32, cfg.heads = 4, cfg.rel_dim = 16;
  cfg.lambda_p = 0, cfg.lambda_c = 0;  // pure denoising: the target grasp itself penetrates nothing we care about
  FuncoModel model(cfg);
  nn::VqVae vq(nn::VqVaeConfig{});
  const float scale = 0.05f;
  nn::Tensor cloud = sphere_cloud(512, scale);
  ObjectInput obj = make_object_input(vq, cloud, scale);
  auto sphere = fixture::make_sphere(scale, 25, cfg.object_dim, 1);
  obj.sdf = sphere->input.sdf;
  HandInput h = make_hand_input(f.tensors, cfg);
  auto [T, q] = fixture::centred_grasp(f, 0.0);
  T.t += Eigen::Vector3d(0, 0, 0.08);
  FkWorkspace ws(f.hand.model);
  GraspTarget g = grasp_target(f.hand.model, f.hand.functional, T, q, ws);

  Schedule sched(cfg);
  nn::Adam adam(model.named_parameters(), {.lr = 5e-3f});
  nn::Rng rng(11);
  double first = 0, last = 0;
  const int steps = 900;
  for (int s = 0; s < steps; ++s) {
    if (s == steps / 2) adam.set_lr(1.5e-3f);
    std::vector<LossRow> rows(12);
    for (auto& r : rows) {
      r.reference = int(rng.randint(f.tensors.references));
      r.t = rng.randint(cfg.T);
      target_to_x0(g, f.tensors, r.reference, scale, r.x0.data());
    }
    nn::Tensor eps = nn::Tensor::randn({12, kSlots, 6}, rng);
    adam.zero_grad();
    LossTerms L = diffusion_loss(model, sched, {&h}, {&obj}, rows, eps);
    L.total.backward();
    nn::clip_grad_norm(model.parameters(), 1.f);
    adam.step();
    if (s < 20) first += L.total.item() / 20;
    if (s >= steps - 20) last += L.total.item() / 20;
  }
  std::printf("[ overfit ] loss %.3f -> %.3f\n", first, last);
  EXPECT_LT(last, 0.5 * first);

  Generator gen(model, vq, f.hand.model, f.hand.functional, f.tensors);
  Generated out = gen.generate(cloud, scale, "shape+sphere", 8, 5);
  ASSERT_EQ(out.records.size(), 8u);
  std::vector<Eigen::Vector3d> truth = part_origins(f.hand, T, q);
  double worst_pos = 0, worst_q = 0, mean_pos = 0;
  for (size_t i = 0; i < out.records.size(); ++i) {
    const grasps::GraspRecord& r = out.records[i];
    double d = worst_distance(part_origins(f.hand, Pose::from(r.T_w), r.q), truth);
    worst_pos = std::max(worst_pos, d);
    mean_pos += d / double(out.records.size());
    for (int j = 0; j < f.hand.model.dof(); ++j) worst_q = std::max(worst_q, std::abs(r.q[j] - q[j]));
    EXPECT_EQ(r.object, "shape+sphere");
  }
  std::printf("[ overfit ] generated part positions: mean worst-part error %.1f mm, worst %.1f mm; worst joint error %.3f rad\n",
              1e3 * mean_pos, 1e3 * worst_pos, worst_q);
  EXPECT_LT(worst_pos, 0.02);  // 2 cm on every part of every generated grasp (object radius 5 cm)
  EXPECT_LT(worst_q, 0.25);
}
