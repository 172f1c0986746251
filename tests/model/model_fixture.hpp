#pragma once
// Shared fixtures of the model tests: the procedural hand, an analytic sphere object (SDF grid + patch
// conditioning) and a grasp of the hand around it. No data folder needed.
#include <cmath>
#include <memory>
#include <vector>

#include "datasets/hand/hand_registry.hpp"
#include "models/funco/diffusion.hpp"
#include "models/hand/targets.hpp"

namespace funco::model::fixture {

struct SphereObject {
  std::vector<float> values;
  ObjectInput input;
};

// Sphere of radius r at the origin: exact SDF on a grid of spacing h over [-L, L]^3, M patch centres on its
// surface, random patch features.
inline std::unique_ptr<SphereObject> make_sphere(float r, int64_t M, int64_t object_dim, uint64_t seed, float L = 0.16f,
                                                 float h = 0.004f) {
  auto s = std::make_unique<SphereObject>();
  const int n = int(std::lround(2 * L / h)) + 1;
  s->values.resize(size_t(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        float x = -L + h * i, y = -L + h * j, z = -L + h * k;
        s->values[i + size_t(n) * (j + size_t(n) * k)] = std::sqrt(x * x + y * y + z * z) - r;
      }
  s->input.sdf = {s->values.data(), {n, n, n}, {-L, -L, -L}, h};
  nn::Rng rng(seed);
  s->input.conditioning = Tensor::randn({M, object_dim}, rng, 0.5f);
  s->input.centres = Tensor({M, 3});
  for (int64_t m = 0; m < M; ++m) {  // Fibonacci sphere
    double z = 1 - 2 * (m + 0.5) / double(M), rho = std::sqrt(1 - z * z), phi = 2.399963 * double(m);
    s->input.centres.data()[m * 3] = float(r * rho * std::cos(phi));
    s->input.centres.data()[m * 3 + 1] = float(r * rho * std::sin(phi));
    s->input.centres.data()[m * 3 + 2] = float(r * z);
  }
  s->input.scale = r;
  return s;
}

struct HandFixture {
  LoadedHand hand;
  HandTensors tensors;
  HandFixture() : hand(load_hand({}, "parametric")), tensors(make_hand_tensors(hand.model, hand.functional, 4, 1)) {}
};

// A grasp with the hand's parts gathered around the origin: the palm 3 cm below the centre of the parts.
inline std::pair<Pose, Eigen::VectorXd> centred_grasp(const HandFixture& f, double shift = 0.0) {
  FkWorkspace ws(f.hand.model);
  Eigen::VectorXd q = f.hand.functional.q_canon;
  forward_kinematics(f.hand.model, Pose::identity(), q, ws);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (auto& p : f.hand.functional.parts) c += ws.link[p.frame_link] * p.local.t;
  c /= double(f.hand.functional.parts.size());
  Pose T{Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(), Eigen::Vector3d::Zero()};
  T.t = -(T.R * c) + Eigen::Vector3d(shift, 0, 0);
  return {T, q};
}

}  // namespace funco::model::fixture
