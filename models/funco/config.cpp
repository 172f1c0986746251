#include "models/funco/config.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "models/funco/model.hpp"  // kOnGeom, kNnGeom (and kNodeAttr) for weight_count
#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/io.hpp"

namespace funco::model {

// cpu: the struct defaults (D 96, Dr 32, 4 units) with a batch and learning rate for a short two-core budget.
FuncoConfig cpu_config() {
  FuncoConfig c;
  c.batch = 8, c.lr = 1e-3f, c.lr_step = 10, c.epochs = 40;
  return c;
}

FuncoConfig paper_config() {
  FuncoConfig c;
  c.name = "paper";
  c.node_dim = 256, c.rel_dim = 64, c.units = 6, c.heads = 8, c.ffn_mult = 4;
  c.pointnet = {64, 128, 256};
  c.mp_layers = 3;
  c.batch = 48;
  return c;
}

FuncoConfig tiny_config() {
  FuncoConfig c;
  c.name = "tiny";
  c.node_dim = 16, c.rel_dim = 8, c.units = 2, c.heads = 2, c.ffn_mult = 2;
  c.pointnet = {16, 16};
  c.mp_layers = 1;
  c.batch = 2, c.timesteps_per_grasp = 2, c.surface_points = 8;
  c.lr = 1e-3f;
  return c;
}

bool is_preset(const std::string& n) { return n == "paper" || n == "cpu" || n == "tiny"; }

static FuncoConfig preset(const std::string& n) {
  if (n == "paper") return paper_config();
  if (n == "tiny") return tiny_config();
  return cpu_config();
}

// Upper bounds with a wide margin over the presets (paper: D 256, Dr 64, 6 units, 8 heads, FFN x4, PointNet up to
// 256, 3 message rounds, T 1000, batch 48 x 10 timesteps), so that a damaged or hostile config — a checkpoint's, or a
// file given to `train --config` — is refused by its field before anything is sized from it.
void FuncoConfig::validate() const {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("model config: " + what);
  };
  auto range = [&](const char* field, double v, double lo, double hi) {
    need(v >= lo && v <= hi, strprintf("%s %.10g is outside [%g, %g]", field, v, lo, hi));
  };
  need(slots == 25, "slots must be 25 (the annotation schema)");
  range("node_dim", double(node_dim), 1, 4096);
  range("heads", double(heads), 1, 128);
  need(node_dim % heads == 0, "node_dim must be a multiple of heads");
  range("rel_dim", double(rel_dim), 1, 4096);
  range("units", double(units), 1, 64);
  range("ffn_mult", double(ffn_mult), 1, 32);
  range("mp_layers", double(mp_layers), 0, 64);
  range("pointnet layers", double(pointnet.size()), 1, 16);
  for (auto w : pointnet) range("pointnet width", double(w), 1, 8192);
  range("object_dim", double(object_dim), 1, 8192);
  range("max_hops", double(max_hops), 1, 64);
  range("length_unit", length_unit, 1e-4, 10);
  range("T", double(T), 2, 100000);
  need(beta_start > 0 && beta_end >= beta_start && beta_end < 1, "need 0 < beta_start <= beta_end < 1");
  range("ddim_steps", double(ddim_steps), 1, double(T));
  need(ddim_eta >= 0 && noise_scale >= 0, "ddim_eta and noise_scale must be >= 0");
  need(lambda_p >= 0 && lambda_c >= 0 && contact_threshold > 0, "loss weights must be >= 0");
  range("lr", lr, 1e-12, 10);  // as train --lr
  need(lr_gamma > 0, "lr_gamma must be positive");
  range("lr_step", double(lr_step), 1, 100000);
  range("epochs", double(epochs), 0, 100000);
  need(ema >= 0 && ema < 1, "ema must be in [0, 1)");
  need(clip >= 0, "clip must be >= 0");
  range("batch", double(batch), 1, 65536);
  range("timesteps_per_grasp", double(timesteps_per_grasp), 1, 1000);
  range("batch x timesteps_per_grasp", double(batch) * double(timesteps_per_grasp), 1, 1 << 18);  // rows of a step
  range("surface_points", double(surface_points), 1, 65536);
  // The fields above bound each width; together they could still ask for 1e11 weights (0.4 TB).
  need(weight_count() <= 2e8, strprintf("%.3g weights is more than 2e8 (node_dim, units, ffn_mult, rel_dim, heads, "
                                        "mp_layers or pointnet too large)", weight_count()));
}

double FuncoConfig::weight_count() const {
  const double D = double(node_dim), Dr = double(rel_dim), H = double(heads), F = double(ffn_mult);
  auto chain = [](std::initializer_list<double> dims) {  // an MLP's weights
    double n = 0;
    for (auto it = dims.begin(); std::next(it) != dims.end(); ++it) n += *it * *std::next(it);
    return n;
  };
  double n = 0, in = 4;  // FuncoModel's constructor, in its order
  for (auto w : pointnet) n += in * double(w), in = double(w);
  n += chain({in + kNodeAttr, D, D});
  n += double(mp_layers) * chain({2 * D, D, D});
  n += chain({double(kNnGeom + max_hops + 2), Dr, Dr});
  n += chain({double(object_dim), D, D}) + chain({D, D, D}) + 6 * D;  // object, time, x_embed
  const double unit = D * D + 4 * D * D + kOnGeom * Dr + D * Dr + Dr * Dr + Dr * H + H * Dr * D  // time, ON attention
                      + chain({D, F * D, D})                                                     // ON FFN
                      + 4 * D * D + kNnGeom * Dr + Dr * Dr + 2 * D * Dr + Dr * Dr + Dr * H + H * Dr * D  // NN attention
                      + chain({D, F * D, D});                                                    // FFN
  return n + double(units) * unit + D * 6;  // + head
}

std::vector<std::string> FuncoConfig::differences(const FuncoConfig& o, std::initializer_list<ConfigPart> parts) const {
  std::vector<std::string> out;
  auto in = [&](ConfigPart p) { return std::find(parts.begin(), parts.end(), p) != parts.end(); };
#define FUNCO_DIFF(field, part) \
  if (in(ConfigPart::part) && field != o.field) out.push_back(#field);
  FUNCO_CONFIG_FIELDS(FUNCO_DIFF)
#undef FUNCO_DIFF
  return out;
}

std::string FuncoConfig::to_json() const {
  nlohmann::json j = {{"model", "funco"}, {"name", name}};
#define FUNCO_PUT(field, part) j[#field] = field;
  FUNCO_CONFIG_FIELDS(FUNCO_PUT)
#undef FUNCO_PUT
  return j.dump(2);
}

// Parses config text into a JSON object; InputError naming `where` otherwise.
static nlohmann::json parse_object(const std::string& text, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    fail_input(where, std::string("bad model config: ") + e.what());
  }
  if (!j.is_object()) fail_input(where, "model config must be a JSON object");
  return j;
}

// A number is checked before it is converted to its field's type: converting 1e30 to int64, or 1e300 to float, is
// undefined behaviour, and an integer field given as 2.5 would be truncated silently.
template <class T>
static void check_number(const nlohmann::json& v, const char* key, const std::string& where) {
  if constexpr (std::is_same_v<T, std::vector<int64_t>>) {
    if (v.is_array())
      for (auto& e : v) check_number<int64_t>(e, key, where);
  } else if (v.is_number_float()) {
    const double d = v.get<double>();
    if constexpr (std::is_floating_point_v<T>) {
      if (!(std::abs(d) <= FLT_MAX)) fail_input(where, "model config: " + std::string(key) + " " + v.dump() + " is beyond float's range");
    } else if (!(std::abs(d) <= 9007199254740992.0 && std::floor(d) == d)) {
      fail_input(where, "model config: " + std::string(key) + " " + v.dump() + " is not an integer");
    }
  }
}

// `c` with the keys of `j` on top (each must be a config field), validated.
static FuncoConfig apply(FuncoConfig c, const nlohmann::json& j, const std::string& where) {
  try {
    if (j.contains("model") && j["model"] != "funco") fail_input(where, "not a FunCo model config (model != \"funco\")");
    c.name = j.value("name", c.name);
    for (auto& [k, v] : j.items()) {
      bool known = k == "model" || k == "name";
#define FUNCO_KNOWN(field, part) known = known || k == #field;
      FUNCO_CONFIG_FIELDS(FUNCO_KNOWN)
#undef FUNCO_KNOWN
      if (!known) fail_input(where, "unknown config key '" + k + "'");
    }
#define FUNCO_GET(field, part)                                                  \
  if (j.contains(#field)) check_number<decltype(c.field)>(j[#field], #field, where); \
  c.field = j.value(#field, c.field);
    FUNCO_CONFIG_FIELDS(FUNCO_GET)
#undef FUNCO_GET
    c.validate();
  } catch (const InputError&) {
    throw;
  } catch (const std::invalid_argument& e) {  // validate(): "model config: <field> ..."
    fail_input(where, e.what());
  } catch (const std::exception& e) {
    fail_input(where, std::string("bad model config: ") + e.what());
  }
  return c;
}

// A config without "base": the preset named by "name" (`cpu` when absent) with the keys of `j` on top.
static FuncoConfig from_object(const nlohmann::json& j, const std::string& where) {
  return apply(preset(j.value("name", std::string("cpu"))), j, where);
}

FuncoConfig FuncoConfig::from_json(const std::string& text, const std::string& where) {
  return from_object(parse_object(text, where), where);
}

// A file's "base" names the config it starts from (a preset, or a file relative to this one), so a variant states
// only what it changes (its "name" then only relabels); chains are followed to a preset or a file without one.
static FuncoConfig resolve_chain(const std::string& s, int depth) {
  if (is_preset(s)) return preset(s);
  nlohmann::json j = parse_object(read_file(s), s);
  if (!j.contains("base")) return from_object(j, s);
  if (!j["base"].is_string()) fail_input(s, "config 'base' must be a preset name or a file path");
  if (depth >= 8) fail_input(s, "config 'base' chain is longer than 8 files (a cycle?)");
  std::string base = j["base"];
  if (!is_preset(base)) base = (std::filesystem::path(s).parent_path() / base).string();
  j.erase("base");
  return apply(resolve_chain(base, depth + 1), j, s);
}

FuncoConfig FuncoConfig::resolve(const std::string& s) { return resolve_chain(s, 0); }

}  // namespace funco::model
