#include "stages/generate.hpp"

#include "stages/simulate.hpp"

#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>

#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "datasets/synth/synthesizer.hpp"
#include "datasets/object/object_cache.hpp"
#include "models/funco/checkpoint.hpp"
#include "models/funco/object_input.hpp"
#include "models/nn/kernels.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco {

nlohmann::json GenerateResult::to_json() const {
  const double n = std::max<double>(1, double(grasps.size()));
  double worst = 0, mean = 0;
  for (double r : ik_rms) worst = std::max(worst, r), mean += r / n;
  return {{"grasps", int64_t(grasps.size())},
          {"cloud_points", cloud_points},
          {"object_scale", object_scale},
          {"ik_rms_mean_m", mean},
          {"ik_rms_max_m", worst},
          {"seconds", {{"encode", timing.encode}, {"diffusion", timing.diffusion}, {"ik", timing.ik}}},
          {"seconds_per_grasp", {{"encode", timing.encode / n}, {"diffusion", timing.diffusion / n}, {"ik", timing.ik / n},
                                 {"total", (timing.encode + timing.diffusion + timing.ik) / n}}}};
}

nn::Tensor read_point_cloud(const fs::path& path) {
  std::string text = read_file(path);
  std::istringstream in(text);
  std::string line;
  std::vector<float> xyz;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
    for (char& c : line)
      if (c == ',' || c == ';' || c == '\t') c = ' ';
    std::istringstream ls(line);
    std::vector<double> v;
    std::string tok;
    while (ls >> tok) {
      char* end = nullptr;
      double d = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end) {
        if (xyz.empty() && v.empty()) goto next_line;  // header line (e.g. "x,y,z")
        fail_input(path.string(), "line " + std::to_string(lineno) + ": '" + tok + "' is not a number");
      }
      v.push_back(d);
    }
    if (v.empty()) continue;
    if (v.size() < 3) fail_input(path.string(), "line " + std::to_string(lineno) + ": expected x y z, got " + std::to_string(v.size()) + " values");
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(v[size_t(a)])) fail_input(path.string(), "line " + std::to_string(lineno) + ": non-finite coordinate");
      xyz.push_back(float(v[size_t(a)]));
    }
  next_line:;
  }
  if (xyz.size() / 3 < 64) fail_input(path.string(), "needs at least 64 points, has " + std::to_string(xyz.size() / 3));
  return nn::Tensor::from({int64_t(xyz.size() / 3), 3}, xyz);
}

fs::path default_model_checkpoint() { return fs::path(FUNCO_SOURCE_DIR) / "models" / "checkpoints" / "funco_cpu.ckpt"; }

GenerateResult run_generate_stage(const fs::path& cache_root, const fs::path& data_dir, const GenerateOptions& opt) {
  if (opt.n < 1) fail_input("--n", "must be at least 1");
  if (opt.object.empty() == opt.cloud.empty()) fail_input("--object/--cloud", "give exactly one of them");
  nn::set_num_threads(opt.jobs);
  model::LoadedFunco ck = model::load_funco_checkpoint(opt.ckpt);
  LoadedHand hand = load_hand(data_dir, opt.hand);
  HandTensors tensors = make_hand_tensors(hand.model, hand.functional);  // the cached defaults (16 refs, seed 1)
  nn::Tensor cloud;
  double scale = 0;
  std::string name = opt.name;
  std::optional<object::ObjectModel> object;  // with --object (its SDF serves --refine)
  if (!opt.object.empty()) {
    object = object_model(cache_root, data_dir, opt.object);  // cached object or analytic shape
    cloud = model::strided_cloud(object->samples.points, ck.vqvae->config().num_points);
    scale = object->scale;
    if (name.empty()) name = opt.object;
  } else {
    nn::Tensor raw = read_point_cloud(opt.cloud);
    for (int64_t i = 0; i < raw.size(0); ++i)
      scale = std::max(scale, std::sqrt(double(raw.data()[i * 3]) * raw.data()[i * 3] + double(raw.data()[i * 3 + 1]) * raw.data()[i * 3 + 1] +
                                        double(raw.data()[i * 3 + 2]) * raw.data()[i * 3 + 2]));
    std::vector<float> v(raw.data(), raw.data() + raw.numel());
    cloud = model::strided_cloud(v, ck.vqvae->config().num_points);
    if (name.empty()) name = "cloud+" + opt.cloud.stem().string();
    if (!(scale > 1e-4)) fail_input(opt.cloud.string(), "the cloud has no extent about the origin");
  }
  model::Generator gen(*ck.model, *ck.vqvae, hand.model, hand.functional, tensors);
  model::Generated g = gen.generate(cloud, scale, name, opt.n, opt.seed);
  GenerateResult r;
  r.grasps = std::move(g.records);
  r.ik_rms = std::move(g.ik_rms);
  r.timing = g.timing;
  r.cloud_points = cloud.size(0);
  r.object_scale = scale;
  if (opt.refine) {
    // Not the paper's method: the synthesiser's LM refinement (contact, force closure, penetration, self,
    // limits) started from each generated grasp. Needs the object's SDF.
    if (!object) fail_input("--refine", "needs --object (the object's SDF), not --cloud");
    synth::SynthOptions so;
    so.jobs = opt.jobs;
    const synth::GraspSynthesizer syn(hand.model, hand.functional, *object, so);
    auto t0 = std::chrono::steady_clock::now();
    for (auto& rec : r.grasps) {
      rec = syn.refine(rec);
      rec.method += "+refine";
    }
    r.timing.ik += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (!opt.out.empty()) grasps::write_grasps(opt.out, r.grasps);
  return r;
}

}  // namespace funco
