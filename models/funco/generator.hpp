#pragma once
// Grasp generation for one hand (docs/design.md §10–11): encode the object with the frozen VQ-VAE, condition the
// denoiser once (N, E, O, R), run the batched stochastic DDIM, turn each x̂0 into part positions and a wrist
// pose and realise them with IK → GraspRecords (method "funco"). Works for any annotated hand.
#include <array>
#include <string>
#include <vector>

#include "datasets/grasps/record.hpp"
#include "models/funco/diffusion.hpp"
#include "models/funco/realiser.hpp"
#include "models/nn/packed_weights.hpp"
#include "models/nn/vqvae.hpp"

namespace funco::model {

struct GenerateTiming {
  double encode = 0;     // s: VQ-VAE encoding + conditioning (N, E, object tokens)
  double diffusion = 0;  // s: the DDIM steps
  double ik = 0;         // s: all IK solves
};

struct Generated {
  std::vector<grasps::GraspRecord> records;
  std::vector<std::array<float, kSlots * kStateDim>> x0;  // the sampled states
  std::vector<int> reference;                            // reference configuration per grasp
  std::vector<double> ik_rms;                            // m, IK fit of the part positions
  GenerateTiming timing;
};

class Generator {
 public:
  // Everything must outlive the generator. `tensors` are the hand's HandTensors (same functional options as fh).
  Generator(const FuncoModel& model, const nn::VqVae& vqvae, const HandModel& hand, const FunctionalHand& fh,
            const HandTensors& tensors);

  // n grasps on the object given by its cloud [N, 3] (object frame, m) and scale (m, bounding radius).
  Generated generate(const Tensor& cloud, double object_scale, const std::string& object_name, int64_t n, uint64_t seed);
  // Off: every linear op through the plain GEMM (the baseline `funco bench generate` measures against).
  void set_packed_weights(bool on) { packed_on_ = on; }
  // DDIM steps, η and injected-noise scale instead of the config's (negative fields keep it). The noise scale is
  // a sampling temperature: below 1 the samples are less diverse (docs/model.md measures the settings).
  void set_sampling(const SamplingOverrides& s) { sampling_ = s; }

 private:
  const FuncoModel& model_;
  const nn::VqVae& vq_;
  const HandTensors& t_;
  HandInput input_;
  Schedule sched_;
  PartRealiser realiser_;
  nn::PackedWeights packed_;  // the model's weights, packed on first use (they must not change meanwhile)
  bool packed_on_ = true;
  SamplingOverrides sampling_;
};

}  // namespace funco::model
