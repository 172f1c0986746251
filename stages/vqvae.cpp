#include "stages/vqvae.hpp"

#include <cstdio>

#include "datasets/object/object_cache.hpp"
#include "datasets/object/split.hpp"
#include "pipeline/core/cache.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/progress.hpp"

namespace funco {

namespace fs = std::filesystem;
static constexpr int kStageVersion = 1;

fs::path default_vqvae_checkpoint() { return fs::path(FUNCO_SOURCE_DIR) / "models" / "checkpoints" / "vqvae.ckpt"; }

static nn::Tensor cloud_of(const object::ObjectModel& m, int64_t points) {
  const int64_t n = int64_t(m.samples.size());
  if (n == 0) throw InputError(m.name + ": object has no surface samples");
  const int64_t k = std::min(points, n);
  std::vector<float> v(size_t(k * 3));
  for (int64_t i = 0; i < k; ++i)
    for (int c = 0; c < 3; ++c) v[size_t(i * 3 + c)] = m.samples.points[size_t((i * n / k) * 3 + c)];
  return nn::Tensor::from({k, 3}, v);
}

nn::Tensor object_cloud(const fs::path& cache_root, const fs::path& data_dir, const std::string& object, int64_t points) {
  return cloud_of(object::load_object(cache_root, data_dir, object), points);
}

VqStageResult run_vqvae_stage(const fs::path& cache_root, const fs::path& data_dir, const VqStageOptions& opt, bool force) {
  std::vector<std::string> train, held_out;
  nlohmann::json inputs = nlohmann::json::object();
  for (const auto& e : object::read_split(data_dir)) {
    if (!e.present) continue;
    (e.split == "train" ? train : held_out).push_back(e.name);
    inputs[e.name] = hex64(hash_file(e.mesh_path));
  }
  if (train.empty()) throw InputError(object::split_file(data_dir).string() + ": no train object is present");
  nlohmann::json key = {{"objects", inputs},
                        {"config", nlohmann::json::parse(opt.config.to_json())},
                        {"epochs", opt.epochs},
                        {"copies", opt.copies},
                        {"points", opt.points_per_cloud},
                        {"seed", opt.seed},
                        {"batch", opt.train.batch},
                        {"lr", opt.train.lr}};
  StageCache cache(cache_root, "vqvae", kStageVersion);
  const std::string item = "vqvae." + hex64(hash64(key.dump())).substr(0, 8);
  VqStageResult res;
  res.checkpoint = cache.path(item, ".ckpt");
  const fs::path history_path = cache.path(item, ".json");
  auto clouds_of = [&](const std::vector<std::string>& names, int64_t copies) {
    std::vector<nn::Tensor> out;
    for (const auto& n : names) {
      nn::Tensor c = object_cloud(cache_root, data_dir, n, opt.points_per_cloud);
      for (int64_t k = 0; k < copies; ++k) out.push_back(c);
    }
    return out;
  };
  // Training is cached (checkpoint + history); the evaluation below is cheap and always recomputed.
  std::unique_ptr<nn::VqVae> model;
  nlohmann::json history;
  if (!force && cache.fresh(item, key)) {
    try {
      history = nlohmann::json::parse(read_cache_file(history_path));
      model = nn::load_vqvae(res.checkpoint);
    } catch (const std::exception&) {
      model.reset();
    }
  }
  if (!model) {
    std::vector<nn::Tensor> train_clouds = clouds_of(train, opt.copies);
    Progress bar("vqvae epochs", size_t(opt.epochs));
    auto trained = nn::train_vqvae(train_clouds, opt.config, opt.epochs, opt.seed,
                                   [&](const nn::VqEpochStats&) { bar.tick(); }, opt.train);
    bar.finish();
    res.rebuilt = true;
    model = std::move(trained.model);
    history = nlohmann::json::array();
    for (const auto& s : trained.history)
      history.push_back({{"epoch", s.epoch}, {"steps", s.steps}, {"chamfer", s.chamfer}, {"codes_used", s.codes_used},
                         {"perplexity", s.perplexity}, {"restarted", s.restarted}, {"seconds", s.seconds}});
    nn::save_vqvae(res.checkpoint, *model);
    write_file_atomic(history_path, history.dump(1));
    cache.commit(item, key, {res.checkpoint, history_path});
  }
  const auto& last = history.back();
  // Codebook usage over the frozen encodings of every present object (train and held-out).
  // Evaluated on the clouds the encoder sees at use (object_cloud: 8192 samples, thinned by encode()).
  std::vector<nn::Tensor> once = clouds_of(train, 1), val = clouds_of(held_out, 1);
  std::vector<int> used(size_t(opt.config.codebook_size), 0);
  for (const auto* set : {&once, &val})
    for (const auto& c : *set)
      for (int64_t code : model->encode(c).codes.data) used[size_t(code)] = 1;
  int codes_used = 0;
  for (int u : used) codes_used += u;
  res.report = {{"train_objects", train.size()},
                {"validate_objects", held_out.size()},
                {"parameters", model->num_parameters()},
                {"epochs", opt.epochs},
                {"steps", last["steps"]},
                {"train_chamfer", nn::evaluate_chamfer(*model, once)},
                {"validate_chamfer", val.empty() ? nlohmann::json(nullptr) : nlohmann::json(nn::evaluate_chamfer(*model, val))},
                {"codes_used_last_epoch", last["codes_used"]},
                {"perplexity_last_epoch", last["perplexity"]},
                {"codes_used_by_objects", codes_used},
                {"history", history}};
  return res;
}

}  // namespace funco
