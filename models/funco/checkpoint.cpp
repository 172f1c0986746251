#include "models/funco/checkpoint.hpp"

#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"
#include "training/vqvae_training.hpp"

namespace funco::model {

FunctionalOptions Representation::options() const {
  FunctionalOptions o;
  o.fpa = fpa, o.cfa = cfa;
  return o;
}

std::string Representation::describe() const {
  return std::string("fpa=") + (fpa ? "on" : "off") + ", cfa=" + (cfa ? "on" : "off");
}

std::string Representation::flags() const {
  std::string f = fpa ? "" : "--no-fpa";
  if (!cfa) f += f.empty() ? "--no-cfa" : " --no-cfa";
  return f;
}

void require_representation(const std::filesystem::path& ckpt, const Representation& trained, const Representation& asked,
                            const std::string& advice) {
  if (trained == asked) return;
  const std::string by = asked.flags().empty() ? "without --no-fpa/--no-cfa the command" : asked.flags();
  fail_input(ckpt.string(), "the checkpoint was trained with " + trained.describe() + "; " + by + " asks for " + asked.describe() +
                                "; " + advice);
}

static Representation representation_from_json(const nlohmann::json& j, const std::string& where) {
  Representation r;
  if (!j.contains("representation")) return r;  // written before the ablations: FunCo's own representation
  const nlohmann::json& v = j["representation"];
  for (const char* key : {"fpa", "cfa"})
    if (!v.is_object() || !v.contains(key) || !v[key].is_boolean())
      fail_input(where, std::string("checkpoint config: representation.") + key + " must be true or false");
  r.fpa = v["fpa"].get<bool>(), r.cfa = v["cfa"].get<bool>();
  return r;
}

void save_funco_checkpoint(const std::filesystem::path& path, const FuncoModel& model, const nn::VqVae& vqvae,
                           const nn::Adam* optim, const nlohmann::json& meta, const nn::WeightEma* ema,
                           const Representation& representation) {
  nn::Checkpoint ck;
  nlohmann::json cfg = {{"format", "funco"},
                        {"funco", nlohmann::json::parse(model.config().to_json())},
                        {"vqvae", nlohmann::json::parse(vqvae.config().to_json())},
                        {"representation", {{"fpa", representation.fpa}, {"cfa", representation.cfa}}},
                        {"meta", meta}};
  ck.config = cfg.dump();
  for (auto& [n, p] : model.named_parameters()) ck.tensors.emplace_back("model." + n, p.value().contiguous());
  for (auto& [n, p] : vqvae.named_parameters()) ck.tensors.emplace_back("vqvae." + n, p.value().contiguous());
  if (optim)
    for (auto& [n, t] : optim->state()) ck.tensors.emplace_back("optim." + n, t);
  if (ema) nn::save_weight_average(ck, *ema);
  nn::save_checkpoint(path, ck);
}

// InputError naming `where` when the checkpoint's "model." tensors hold fewer weights than `c` asks for. Its tensors
// are what the file holds, so this bounds the model by the file's length: a config within validate()'s bounds may
// still ask for 2e8 weights (0.8 GB) that the file does not have. Called before the model is built.
static void check_funco_weights(const FuncoConfig& c, const nn::Checkpoint& ck, const std::string& where) {
  double stored = 0;
  for (auto& [name, t] : ck.tensors)
    if (name.rfind("model.", 0) == 0) stored += double(t.numel());
  if (c.weight_count() > stored)
    fail_input(where, strprintf("its model config (node_dim %lld, rel_dim %lld, units %lld, ffn_mult %lld, heads %lld, "
                                "mp_layers %lld) needs at least %.0f weights, the checkpoint holds %.0f",
                                (long long)c.node_dim, (long long)c.rel_dim, (long long)c.units, (long long)c.ffn_mult,
                                (long long)c.heads, (long long)c.mp_layers, c.weight_count(), stored));
}

LoadedFunco load_funco_checkpoint(const std::filesystem::path& path) {
  const std::string where = path.string();
  LoadedFunco out;
  out.raw = nn::load_checkpoint(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(out.raw.config);
  } catch (const std::exception& e) {
    fail_input(where, std::string("checkpoint config is not JSON: ") + e.what());
  }
  if (!j.is_object() || j.value("format", std::string()) != "funco" || !j.contains("funco") || !j.contains("vqvae"))
    fail_input(where, "not a FunCo model checkpoint (no funco/vqvae config)");
  out.config = FuncoConfig::from_json(j["funco"].dump(), where);  // bounded field by field
  out.representation = representation_from_json(j, where);
  out.meta = j.value("meta", nlohmann::json::object());
  check_funco_weights(out.config, out.raw, where);
  out.model = std::make_unique<FuncoModel>(out.config);
  nn::load_model(out.raw, *out.model, where);
  const nn::VqVaeConfig vq_config = nn::VqVaeConfig::from_json(j["vqvae"].dump(), where);
  nn::check_vqvae_weights(vq_config, out.raw, "vqvae.", where + " (embedded VQ-VAE)");
  out.vqvae = std::make_unique<nn::VqVae>(vq_config);
  nn::Checkpoint vq;  // the embedded encoder's tensors under the names load_model expects
  for (auto& [n, t] : out.raw.tensors)
    if (n.rfind("vqvae.", 0) == 0) vq.tensors.emplace_back("model." + n.substr(6), t);
  nn::load_model(vq, *out.vqvae, where + " (embedded VQ-VAE)");
  return out;
}

void use_weight_average(LoadedFunco& ck, const std::string& where) {
  if (!nn::has_weight_average(ck.raw)) fail_input(where, "holds no weight average (trained without `ema`)");
  nn::load_model(ck.raw, *ck.model, where, "ema.");
}

LoadedFunco average_funco_checkpoints(const std::vector<std::filesystem::path>& paths) {
  if (paths.empty()) fail_input("--average", "no checkpoints given");
  LoadedFunco out = load_funco_checkpoint(paths.front());
  auto mean = out.model->named_parameters();  // the first's weights, overwritten with the mean at the end
  std::vector<std::vector<double>> acc(mean.size());
  for (size_t i = 0; i < mean.size(); ++i) acc[i].assign(mean[i].second.value().data(), mean[i].second.value().data() + mean[i].second.value().numel());
  const auto vq0 = out.vqvae->named_parameters();
  nlohmann::json sources = nlohmann::json::array({paths.front().string()});
  for (size_t k = 1; k < paths.size(); ++k) {
    LoadedFunco l = load_funco_checkpoint(paths[k]);
    auto diff = out.config.weight_differences(l.config);
    if (!diff.empty()) fail_input(paths[k].string(), "has another architecture than " + paths.front().string() + " (" + diff.front() + ")");
    const auto vq = l.vqvae->named_parameters();
    bool same_vq = vq.size() == vq0.size();
    for (size_t i = 0; same_vq && i < vq.size(); ++i) same_vq = vq[i].second.value().to_vector() == vq0[i].second.value().to_vector();
    if (!same_vq) fail_input(paths[k].string(), "embeds another VQ-VAE than " + paths.front().string());
    if (l.representation != out.representation)
      fail_input(paths[k].string(), "was trained with " + l.representation.describe() + ", " + paths.front().string() +
                                        " with " + out.representation.describe());
    auto p = l.model->named_parameters();
    for (size_t i = 0; i < p.size(); ++i)
      for (size_t e = 0; e < acc[i].size(); ++e) acc[i][e] += p[i].second.value().data()[e];
    sources.push_back(paths[k].string());
  }
  for (size_t i = 0; i < mean.size(); ++i) {
    float* w = mean[i].second.mutable_value().data();
    for (size_t e = 0; e < acc[i].size(); ++e) w[e] = float(acc[i][e] / double(paths.size()));
  }
  out.meta = {{"averaged", sources}, {"first_meta", out.meta}};
  return out;
}

}  // namespace funco::model
