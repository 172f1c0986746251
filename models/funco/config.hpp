#pragma once
// Configuration of the FunCo-Grasp model and its training (docs/design.md §10). Presets: `paper` (the paper's sizes),
// `cpu` (trains on two cores in about an hour), `tiny` (unit tests). Serialised as JSON inside checkpoints and
// readable from configs/*.json.
#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

namespace funco::model {

// What a field is about. A warm start keeps the weights, so it must match the architecture and the noise schedule
// they were trained for; sampling, loss and training fields may change.
enum class ConfigPart { architecture, schedule, sampling, loss, training };

// Every field of FuncoConfig once, with its part: JSON reading and writing and config comparison iterate this list.
#define FUNCO_CONFIG_FIELDS(X)                                                                                        \
  X(slots, architecture) X(node_dim, architecture) X(rel_dim, architecture) X(units, architecture)                \
  X(heads, architecture) X(ffn_mult, architecture) X(pointnet, architecture) X(mp_layers, architecture)           \
  X(max_hops, architecture) X(length_unit, architecture) X(object_dim, architecture)                               \
  X(T, schedule) X(beta_start, schedule) X(beta_end, schedule)                                                    \
  X(ddim_steps, sampling) X(ddim_eta, sampling) X(noise_scale, sampling)                                          \
  X(lambda_p, loss) X(lambda_c, loss) X(contact_threshold, loss) X(surface_points, loss)                          \
  X(lr, training) X(lr_step, training) X(lr_gamma, training) X(epochs, training) X(batch, training)               \
  X(timesteps_per_grasp, training) X(clip, training) X(seed, training) X(ema, training)

struct FuncoConfig {
  std::string name = "cpu";
  // ---- architecture
  int64_t slots = 25;        // schema slots (fixed by the annotation schema)
  int64_t node_dim = 96;     // D: node feature width
  int64_t rel_dim = 32;      // relation state width (ON and NN)
  int64_t units = 4;         // denoiser units (ON cross-attention + FFN, NN self-attention + FFN each)
  int64_t heads = 4;
  int64_t ffn_mult = 2;      // FFN hidden = ffn_mult · D
  std::vector<int64_t> pointnet{64, 128};  // shared per-point MLP of the part-cloud encoder (input 4 implicit)
  int64_t mp_layers = 2;     // message-passing rounds over the hand graph
  int64_t max_hops = 8;      // hop distances ≥ this share one bucket (plus one for unreachable)
  float length_unit = 0.1f;  // m: hand-internal lengths (part clouds, reference and node–node translations)
  int64_t object_dim = 68;   // per-patch conditioning width (VQ-VAE features + centre + scale)
  // ---- diffusion
  int64_t T = 1000;          // linear β schedule from beta_start to beta_end over T steps
  float beta_start = 1e-4f, beta_end = 0.02f;
  int64_t ddim_steps = 20;
  float ddim_eta = 1.f;
  float noise_scale = 0.2f;  // multiplies the injected noise only; the direction term keeps the unscaled σ
  // ---- loss
  float lambda_p = 1.f;       // penetration (object-scale units), weighted by ᾱ_t²
  float lambda_c = 0.1f;      // contact
  float contact_threshold = 0.005f;  // m: a part is a contact part of a training grasp when its region is this close
  // ---- training
  float lr = 1.41e-4f;
  int64_t lr_step = 20;       // epochs
  float lr_gamma = 0.8f;
  int64_t epochs = 300;
  int64_t batch = 48;         // grasps per step
  int64_t timesteps_per_grasp = 10;
  float clip = 1.f;           // global gradient-norm clip (0 = off)
  int64_t surface_points = 32;  // part surface points per slot used by the losses (of the hand's P)
  uint64_t seed = 1;
  float ema = 0.f;            // decay of the weight average exported and kept per epoch (0 = off; 0.9997 ≈ 3,300 steps)

  void validate() const;  // std::invalid_argument naming the field (and its bounds)
  // The weights of the model's linear layers (FuncoModel's constructor; no biases or norms): a lower bound of its
  // parameters, known before the model is built, so a checkpoint's config can be checked against its tensors.
  double weight_count() const;
  // The fields of `parts` in which this config and `other` differ, in declaration order.
  std::vector<std::string> differences(const FuncoConfig& other, std::initializer_list<ConfigPart> parts) const;
  // The fields that decide what the weights mean (architecture and noise schedule): a warm start and a weight
  // average need none of them to differ.
  std::vector<std::string> weight_differences(const FuncoConfig& other) const {
    return differences(other, {ConfigPart::architecture, ConfigPart::schedule});
  }
  std::string to_json() const;
  // Parses to_json() text (missing keys keep the defaults of the preset named by "name", else `cpu`);
  // InputError naming `where` on malformed or invalid configs.
  static FuncoConfig from_json(const std::string& text, const std::string& where);
  // A preset name (paper, cpu, tiny) or a path to a JSON file; a file's optional "base" (a preset or a path
  // relative to the file) gives the values its own keys override.
  static FuncoConfig resolve(const std::string& name_or_file);
};

FuncoConfig paper_config();
FuncoConfig cpu_config();
FuncoConfig tiny_config();
bool is_preset(const std::string& name);

}  // namespace funco::model
