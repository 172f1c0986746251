#include "models/funco/generator.hpp"

#include <chrono>
#include <optional>
#include <stdexcept>

#include "models/funco/object_input.hpp"

namespace funco::model {

namespace {
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

Generator::Generator(const FuncoModel& model, const nn::VqVae& vqvae, const HandModel& hand, const FunctionalHand& fh,
                     const HandTensors& tensors)
    : model_(model), vq_(vqvae), t_(tensors), input_(make_hand_input(tensors, model.config())), sched_(model.config()),
      realiser_(hand, fh, tensors) {}

Generated Generator::generate(const Tensor& cloud, double object_scale, const std::string& object_name, int64_t n,
                              uint64_t seed) {
  if (n < 1) throw std::invalid_argument("Generator: n must be >= 1");
  Generated out;
  nn::Rng rng(seed);
  std::optional<nn::PackedWeights::Use> packed;  // each weight packed once, reused by every step and call
  if (packed_on_) packed.emplace(packed_);
  auto t0 = std::chrono::steady_clock::now();
  Conditioning cond;
  {
    nn::NoGradGuard ng;
    ObjectInput obj = make_object_input(vq_, cloud, object_scale);
    std::vector<RowSpec> rows;
    for (int64_t i = 0; i < n; ++i) {
      RowSpec r{0, int(rng.randint(t_.references)), obj.conditioning, obj.centres, obj.scale};
      out.reference.push_back(r.reference);
      rows.push_back(r);
    }
    cond = model_.condition({&input_}, rows);
  }
  out.timing.encode = since(t0);
  t0 = std::chrono::steady_clock::now();
  Tensor x = ddim_sample(model_, sched_, cond, rng, sampling_).contiguous();
  out.timing.diffusion = since(t0);
  t0 = std::chrono::steady_clock::now();
  for (int64_t i = 0; i < n; ++i) {
    std::array<float, kSlots * kStateDim> xi;
    std::copy_n(x.data() + i * kSlots * kStateDim, kSlots * kStateDim, xi.begin());
    double rms = 0;
    grasps::GraspRecord g = realiser_.realise(xi.data(), out.reference[size_t(i)], object_scale, &rms);
    g.object = object_name;
    g.seed = int64_t(seed);
    out.records.push_back(std::move(g));
    out.ik_rms.push_back(rms);
    out.x0.push_back(xi);
  }
  out.timing.ik = since(t0);
  return out;
}

}  // namespace funco::model
