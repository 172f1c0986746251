#include "models/funco/config.hpp"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "pipeline/core/error.hpp"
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

void FuncoConfig::validate() const {
  auto need = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("model config: ") + what);
  };
  need(slots == 25, "slots must be 25 (the annotation schema)");
  need(node_dim > 0 && heads > 0 && node_dim % heads == 0, "node_dim must be a positive multiple of heads");
  need(rel_dim > 0 && units > 0 && ffn_mult > 0 && mp_layers >= 0, "rel_dim, units, ffn_mult must be positive");
  need(!pointnet.empty(), "pointnet needs at least one layer");
  for (auto w : pointnet) need(w > 0, "pointnet widths must be positive");
  need(object_dim > 0, "object_dim must be positive");
  need(max_hops >= 1 && length_unit > 0, "max_hops and length_unit must be positive");
  need(T >= 2 && beta_start > 0 && beta_end >= beta_start && beta_end < 1, "need T >= 2 and 0 < beta_start <= beta_end < 1");
  need(ddim_steps >= 1 && ddim_steps <= T, "ddim_steps must be in [1, T]");
  need(ddim_eta >= 0 && noise_scale >= 0, "ddim_eta and noise_scale must be >= 0");
  need(lambda_p >= 0 && lambda_c >= 0 && contact_threshold > 0, "loss weights must be >= 0");
  need(lr > 0 && lr_step > 0 && lr_gamma > 0 && epochs >= 0, "lr, lr_step, lr_gamma must be positive");
  need(ema >= 0 && ema < 1, "ema must be in [0, 1)");
  need(batch > 0 && timesteps_per_grasp > 0 && surface_points > 0 && clip >= 0, "batch, timesteps_per_grasp, surface_points must be positive");
  // Upper bounds far above any real model (the paper's is 12.8 M parameters), so that a damaged or hostile
  // config is refused instead of allocating terabytes.
  need(node_dim <= 8192 && heads <= 256 && rel_dim <= 8192 && units <= 256 && ffn_mult <= 64 && mp_layers <= 256,
       "node_dim <= 8192, heads <= 256, rel_dim <= 8192, units <= 256, ffn_mult <= 64, mp_layers <= 256");
  need(pointnet.size() <= 64 && object_dim <= 65536, "pointnet has at most 64 layers, object_dim <= 65536");
  for (auto w : pointnet) need(w <= 65536, "pointnet widths must be <= 65536");
  // A rough parameter count (the square terms dominate) must stay below 2e9.
  double params = double(units) * double(8 + 4 * ffn_mult) * double(node_dim) * double(node_dim) +
                  double(mp_layers) * 4.0 * double(node_dim + rel_dim) * double(node_dim + rel_dim);
  for (auto w : pointnet) params += double(w) * double(w);
  need(params <= 2e9, "more than 2e9 parameters (node_dim, units, ffn_mult, mp_layers too large)");
  need(T <= 100000 && max_hops <= 1024, "T <= 100000, max_hops <= 1024");
  need(batch <= (1 << 20) && timesteps_per_grasp <= 10000 && surface_points <= (1 << 20) && epochs <= 100000,
       "batch <= 2^20, timesteps_per_grasp <= 10000, surface_points <= 2^20, epochs <= 100000");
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
#define FUNCO_GET(field, part) c.field = j.value(#field, c.field);
    FUNCO_CONFIG_FIELDS(FUNCO_GET)
#undef FUNCO_GET
    c.validate();
  } catch (const InputError&) {
    throw;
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
