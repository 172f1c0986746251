#include "datasets/synth/synthesizer.hpp"

#include <cmath>
#include <map>
#include <stdexcept>

#include "models/hand/surface_depth.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"

namespace funco::synth {

nlohmann::json options_json(const SynthOptions& o) {
  const EnergyWeights& w = o.weights;
  return {{"palm_distance", {o.palm_distance_min, o.palm_distance_max}},
          {"approach_tilt", o.approach_tilt},
          {"abduction_spread", o.abduction_spread},
          {"open_jitter", o.open_jitter},
          {"max_backoff", o.max_backoff},
          {"close_steps", o.close_steps},
          {"touch_distance", o.touch_distance},
          {"weights", {{"contact", w.contact}, {"palm_weight", w.palm_weight}, {"force_closure", w.force_closure},
                       {"penetration", w.penetration}, {"self", w.self}, {"link_self", w.link_self}, {"limit", w.limit},
                       {"self_distance", w.self_distance}, {"length_unit", w.length_unit}}},
          {"refine_iterations", o.refine_iterations},
          {"lm_lambda", o.lm_lambda},
          {"max_step", {o.max_step_translation, o.max_step_rotation, o.max_step_joint}},
          {"max_penetration", o.max_penetration},
          {"start_penetration", o.start_penetration},
          {"sim_open_fraction", o.sim_open_fraction},
          {"contact_distance", o.contact_distance},
          {"min_fingers", o.min_fingers},
          {"min_opposition", o.min_opposition},
          {"max_palm_distance", o.max_palm_distance},
          {"self_collision", o.self_collision},
          {"samples", {o.sample_spacing, o.min_samples_per_link, o.max_samples_per_link, o.sample_seed}},
          {"check", {"surface depth", kDepthResolution, o.check_penetration}},
          {"max_attempts_per_grasp", o.max_attempts_per_grasp}};
}

// The largest count `set_option` takes (the defaults are at most 150; SynthOptions::validate bounds each count too).
constexpr int kMaxSynthCount = 100000;

void set_option(SynthOptions& o, const std::string& name, double v) {
  EnergyWeights& w = o.weights;
  const std::map<std::string, double*> real = {
      {"palm_distance_min", &o.palm_distance_min}, {"palm_distance_max", &o.palm_distance_max},
      {"approach_tilt", &o.approach_tilt}, {"abduction_spread", &o.abduction_spread}, {"open_jitter", &o.open_jitter},
      {"max_backoff", &o.max_backoff}, {"touch_distance", &o.touch_distance}, {"contact", &w.contact},
      {"palm_weight", &w.palm_weight}, {"force_closure", &w.force_closure}, {"penetration", &w.penetration},
      {"self", &w.self}, {"link_self", &w.link_self}, {"limit", &w.limit}, {"self_distance", &w.self_distance},
      {"lm_lambda", &o.lm_lambda}, {"max_penetration", &o.max_penetration}, {"start_penetration", &o.start_penetration},
      {"contact_distance", &o.contact_distance}, {"min_opposition", &o.min_opposition},
      {"max_palm_distance", &o.max_palm_distance}, {"check_penetration", &o.check_penetration},
      {"sample_spacing", &o.sample_spacing}};
  const std::map<std::string, int*> integer = {{"close_steps", &o.close_steps}, {"refine_iterations", &o.refine_iterations},
                                               {"min_fingers", &o.min_fingers}, {"max_attempts_per_grasp", &o.max_attempts_per_grasp},
                                               {"min_samples_per_link", &o.min_samples_per_link},
                                               {"max_samples_per_link", &o.max_samples_per_link}};
  // Counts (steps, iterations, attempts, samples) are sized from directly: a whole number up to kMaxSynthCount, not
  // 1e10 (whose conversion to int is undefined behaviour) or 2.5 (truncated); a real must be finite.
  if (!std::isfinite(v)) fail_input("--set " + name, "value " + std::to_string(v) + " is not finite");
  if (auto it = real.find(name); it != real.end()) *it->second = v;
  else if (auto jt = integer.find(name); jt != integer.end()) {
    if (!(v >= 0 && v <= kMaxSynthCount && std::floor(v) == v))
      fail_input("--set " + name, strprintf("%g is not a whole number in [0, %d]", v, kMaxSynthCount));
    *jt->second = int(v);
  }
  else if (name == "self_collision") o.self_collision = v != 0;
  else fail_input("SynthOptions", "unknown option '" + name + "'");
}

}  // namespace funco::synth
