#include "stages/train.hpp"

#include "stages/simulate.hpp"  // object_model
#include "stages/vqvae.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "datasets/hand/hand_registry.hpp"
#include "datasets/object/object_cache.hpp"
#include "datasets/object/split.hpp"
#include "models/funco/checkpoint.hpp"
#include "models/funco/object_input.hpp"
#include "models/nn/kernels.hpp"
#include "models/render/canvas.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/lock.hpp"
#include "pipeline/core/progress.hpp"
#include "pipeline/dist/distributed.hpp"
#include "stages/hands.hpp"
#include "stages/targets.hpp"

namespace funco {

using model::FuncoConfig;
using model::LossRow;
using nn::Tensor;

nlohmann::json EpochLog::to_json() const {
  return {{"epoch", epoch},     {"lr", lr},
          {"loss", loss},       {"wrist_t", wrist_t},
          {"wrist_r", wrist_r}, {"other_t", other_t},
          {"other_r", other_r}, {"penetration", penetration},
          {"contact", contact}, {"val_loss", std::isfinite(val_loss) ? nlohmann::json(val_loss) : nlohmann::json()},
          {"val_loss_ema", std::isfinite(val_loss_ema) ? nlohmann::json(val_loss_ema) : nlohmann::json()},
          {"seconds", seconds}, {"rows_per_second", rows_per_second}};
}

EpochLog EpochLog::from_json(const nlohmann::json& j) {
  EpochLog e;
  e.epoch = j.at("epoch"), e.lr = j.at("lr"), e.loss = j.at("loss");
  e.wrist_t = j.at("wrist_t"), e.wrist_r = j.at("wrist_r"), e.other_t = j.at("other_t"), e.other_r = j.at("other_r");
  e.penetration = j.at("penetration"), e.contact = j.at("contact");
  e.val_loss = j.at("val_loss").is_null() ? NAN : j.at("val_loss").get<double>();
  const auto ve = j.value("val_loss_ema", nlohmann::json());  // absent in runs trained before `ema`
  e.val_loss_ema = ve.is_null() ? NAN : ve.get<double>();
  e.seconds = j.at("seconds"), e.rows_per_second = j.at("rows_per_second");
  return e;
}

nlohmann::json TrainResult::to_json() const {
  nlohmann::json h = nlohmann::json::array();
  for (auto& e : history) h.push_back(e.to_json());
  return {{"checkpoint", checkpoint.string()}, {"config", config.name},       {"parameters", parameters},
          {"train_grasps", train_grasps},      {"val_grasps", val_grasps},    {"start_epoch", start_epoch},
          {"epochs", history.empty() ? 0 : history.back().epoch},             {"history", h},
          {"representation", {{"fpa", representation.fpa}, {"cfa", representation.cfa}}}};
}

namespace {

struct Item {
  int hand = 0, object = 0;
  const GraspTarget* target = nullptr;
};

struct Data {
  std::vector<TargetSet> sets;
  std::vector<HandTensors> tensors;
  std::vector<model::HandInput> hands;
  std::vector<std::unique_ptr<object::ObjectModel>> objects;
  std::vector<model::ObjectInput> object_inputs;
  std::vector<std::vector<Item>> train_by_hand;  // per hand
  std::vector<Item> val;
  std::vector<const model::HandInput*> hand_ptrs;
  std::vector<const model::ObjectInput*> object_ptrs;
};

LossRow make_row(const Data& d, const Item& it, int64_t t, int k) {
  LossRow r;
  r.hand = it.hand, r.object = it.object, r.reference = k, r.t = t;
  target_to_x0(*it.target, d.tensors[size_t(it.hand)], k, d.object_inputs[size_t(it.object)].scale, r.x0.data());
  return r;
}

std::string csv_text(const std::vector<EpochLog>& h) {
  std::ostringstream s;
  s << "epoch,lr,loss,wrist_t,wrist_r,other_t,other_r,penetration,contact,val_loss,val_loss_ema,seconds,rows_per_second\n";
  for (auto& e : h) {
    s << e.epoch << ',' << e.lr << ',' << e.loss << ',' << e.wrist_t << ',' << e.wrist_r << ',' << e.other_t << ','
      << e.other_r << ',' << e.penetration << ',' << e.contact << ',';
    for (double v : {e.val_loss, e.val_loss_ema}) {
      if (std::isfinite(v)) s << v;
      s << ',';
    }
    s << e.seconds << ',' << e.rows_per_second << '\n';
  }
  return s.str();
}

// Train (blue) and validation (red) loss against epoch, log10 y axis.
cv::Mat loss_plot(const std::vector<EpochLog>& h) {
  const int W = 800, H = 450, L = 70, R = 20, T = 40, Bm = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double lo = 1e30, hi = -1e30;
  for (auto& e : h)
    for (double v : {e.loss, e.val_loss, e.val_loss_ema})
      if (std::isfinite(v) && v > 0) lo = std::min(lo, std::log10(v)), hi = std::max(hi, std::log10(v));
  if (!(hi >= lo)) lo = -1, hi = 1;
  lo = std::floor(lo * 2) / 2, hi = std::ceil(hi * 2) / 2;
  if (hi - lo < 0.5) hi = lo + 0.5;
  const double e0 = h.empty() ? 0 : double(h.front().epoch), e1 = h.empty() ? 1 : std::max(double(h.back().epoch), e0 + 1);
  auto px = [&](double e, double v) {
    return cv::Point(int(L + (W - L - R) * (e - e0) / (e1 - e0)), int(H - Bm - (H - T - Bm) * (std::log10(v) - lo) / (hi - lo)));
  };
  cv::rectangle(img, {L, T}, {W - R, H - Bm}, cv::Scalar(0, 0, 0), 1);
  for (double y = lo; y <= hi + 1e-9; y += 0.5) {
    cv::Point p = px(e0, std::pow(10, y));
    cv::line(img, {L, p.y}, {W - R, p.y}, cv::Scalar(225, 225, 225), 1);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", std::pow(10, y));
    cv::putText(img, buf, {5, p.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(30, 30, 30));
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "epoch %g", e0);
  cv::putText(img, buf, {L, H - Bm + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(30, 30, 30));
  std::snprintf(buf, sizeof buf, "epoch %g", e1);
  cv::putText(img, buf, {W - R - 80, H - Bm + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(30, 30, 30));
  cv::putText(img, "FunCo training loss (blue: train, red: validation, green: its weight average)", {L, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55,
              cv::Scalar(30, 30, 30));
  auto series = [&](auto get, cv::Scalar col) {
    for (size_t i = 0; i < h.size(); ++i) {
      double v = get(h[i]);
      if (!(std::isfinite(v) && v > 0)) continue;
      cv::circle(img, px(double(h[i].epoch), v), 3, col, cv::FILLED);
      if (i > 0) {
        double u = get(h[i - 1]);
        if (std::isfinite(u) && u > 0) cv::line(img, px(double(h[i - 1].epoch), u), px(double(h[i].epoch), v), col, 2);
      }
    }
  };
  series([](const EpochLog& e) { return e.loss; }, cv::Scalar(200, 90, 20));
  series([](const EpochLog& e) { return e.val_loss; }, cv::Scalar(40, 40, 210));
  series([](const EpochLog& e) { return e.val_loss_ema; }, cv::Scalar(40, 160, 40));
  return img;
}

// Rank 0's copy of a tensor on every rank (contiguous tensors: parameters, optimiser moments, averages).
void broadcast_tensor(Tensor& t) {
  if (!t.is_contiguous()) t = t.contiguous();
  dist::broadcast(t.data(), size_t(t.numel()) * sizeof(float));
}

uint64_t weights_hash(const nn::NamedParams& params) {
  uint64_t h = 0;
  for (auto& [n, p] : params) {
    const Tensor v = p.value().contiguous();
    h = hash64(v.data(), size_t(v.numel()) * sizeof(float), h);
  }
  return h;
}

}  // namespace

// The seven loss terms of a step in StepLoss order (an undefined penetration / contact term is 0), as floats: the
// values the ranks' reduction sums.
static std::vector<float> step_terms(const model::LossTerms& L) {
  return {L.total.item(),   L.wrist_t.item(), L.wrist_r.item(), L.other_t.item(), L.other_r.item(),
          L.penetration.defined() ? L.penetration.item() : 0.f, L.contact.defined() ? L.contact.item() : 0.f};
}

StepLoss train_step(model::FuncoModel& net, const model::Schedule& sched, const std::vector<const model::HandInput*>& hands,
                    const std::vector<const model::ObjectInput*>& objects, const std::vector<LossRow>& rows, const Tensor& eps,
                    int64_t group, nn::Adam& adam, float clip, nn::WeightEma* ema, int shard, int shards) {
  adam.zero_grad();
  std::vector<float> terms(7, 0.f);
  if (shards <= 1) {  // the whole batch here: the one-process step, unchanged
    model::LossTerms L = model::diffusion_loss(net, sched, hands, objects, rows, eps);
    L.total.backward();
    terms = step_terms(L);
  } else {
    if (group < 1 || int64_t(rows.size()) % group != 0) throw std::invalid_argument("train_step: rows are not whole grasps");
    const auto [g0, g1] = dist::shard(int64_t(rows.size()) / group, shard, shards);
    if (g1 > g0) {  // a rank beyond the batch's grasps adds zeros
      const model::LossScale whole = model::loss_scale(hands, rows);
      std::vector<LossRow> mine(rows.begin() + g0 * group, rows.begin() + g1 * group);
      model::LossTerms L =
          model::diffusion_loss(net, sched, hands, objects, mine, eps.slice(0, g0 * group, g1 * group).contiguous(), &whole);
      L.total.backward();
      terms = step_terms(L);
    }
    std::vector<float> buf = nn::pack_gradients(adam.params(), terms);
    dist::allreduce_sum(buf.data(), buf.size());  // the one reduction of the step
    terms = nn::unpack_gradients(adam.params(), buf, terms.size());
  }
  if (clip > 0) nn::clip_grad_norm(net.parameters(), clip);
  adam.step();
  if (ema) ema->update();
  return {terms[0], terms[1], terms[2], terms[3], terms[4], terms[5], terms[6]};
}

TrainResult run_train_stage(const fs::path& cache_root, const fs::path& data_dir, const TrainOptions& opt) {
  FuncoConfig cfg = FuncoConfig::resolve(opt.config);
  if (opt.epochs) cfg.epochs = *opt.epochs;
  if (opt.lr) cfg.lr = *opt.lr;
  if (opt.batch) cfg.batch = *opt.batch;
  try {
    cfg.validate();
  } catch (const std::invalid_argument& e) {
    fail_input("--config " + opt.config, e.what());
  }
  if (opt.out.empty()) fail_input("--out", "a run directory is required");
  const int rank = dist::rank(), ranks = dist::size();
  std::optional<DirLock> lock;  // a second run on the same --out is refused while this one runs
  if (rank == 0) lock.emplace(opt.out);
  const fs::path ckpt = opt.out / "last.ckpt";
  // Threads per process: under mpirun the machine's cores are shared by its ranks (ranks x jobs <= cores).
  const int jobs = dist::threads_per_rank(opt.jobs);
  nn::set_num_threads(jobs);
  if (rank > 0) dist::barrier();  // rank 0 reads the inputs and fills the caches first; the others then read them

  // ---- frozen object encoder
  std::unique_ptr<nn::VqVae> vq;
  // Read once: the targets come from the bytes whose hash is checked on resume and recorded in every checkpoint.
  const GraspFile grasp_file = read_grasp_file(opt.grasps, data_dir);
  const std::string grasps_hash = hex64(grasp_file.hash);
  std::unique_ptr<model::LoadedFunco> resumed, init;  // resumed: this run's last.ckpt; init: a warm start
  // A resume must match the whole config; a warm start only what the weights mean (the architecture and the
  // noise schedule), so it may change the learning rate, loss weights or batch.
  auto load_matching = [&](const fs::path& path, bool weights_only) {
    auto l = std::make_unique<model::LoadedFunco>(model::load_funco_checkpoint(path));
    // Weights trained on other hand tensors mean something else, whatever the config.
    const std::string same = l->representation.flags().empty() ? "without --no-fpa/--no-cfa" : "with " + l->representation.flags();
    model::require_representation(path, l->representation, opt.representation,
                                  "train " + same + (path == ckpt ? " or into a new --out" : " or give another --init"));
    model::FuncoConfig want = cfg;
    want.object_dim = l->config.object_dim;  // set from the checkpoint's own VQ-VAE below
    want.epochs = l->config.epochs;          // a resume may run longer
    using P = model::ConfigPart;
    auto diff = weights_only ? l->config.weight_differences(want)
                             : l->config.differences(want, {P::architecture, P::schedule, P::sampling, P::loss, P::training});
    if (!weights_only && l->config.name != cfg.name) diff.insert(diff.begin(), "name");
    if (!diff.empty()) {
      std::string fields;
      for (auto& f : diff) fields += (fields.empty() ? "" : ", ") + f;
      fail_input(path.string(), "was trained with another " + std::string(weights_only ? "architecture" : "config") + " ('" +
                                    l->config.name + "'; differs in " + fields + "); use the same --config" +
                                    (weights_only ? "" : "/--lr/--batch") + (path == ckpt ? " or a new --out" : ""));
    }
    return l;
  };
  if (fs::exists(ckpt)) {
    resumed = load_matching(ckpt, false);
    if (resumed->meta.value("grasps_hash", std::string()) != grasps_hash)
      fail_input(ckpt.string(), "was trained on another grasp file; use a new --out (and --init to start from it)");
    vq = std::move(resumed->vqvae);
  } else if (!opt.init.empty()) {
    init = load_matching(opt.init, true);
    vq = std::move(init->vqvae);
  } else if (!opt.vqvae.empty()) {
    vq = nn::load_vqvae(opt.vqvae);
  } else if (fs::exists(default_vqvae_checkpoint())) {
    vq = nn::load_vqvae(default_vqvae_checkpoint());  // the committed pre-trained encoder (make vqvae)
  } else {
    vq = std::make_unique<nn::VqVae>(nn::VqVaeConfig{});  // untrained but frozen: centres + scale still carry geometry
  }
  cfg.object_dim = vq->config().feature_dim() + 4;

  // ---- data: targets, hands, objects, split
  Data d;
  std::map<std::string, int> object_index;
  auto load = [&](const std::string& name) -> int {
    auto it = object_index.find(name);
    if (it != object_index.end()) return it->second;
    d.objects.push_back(std::make_unique<object::ObjectModel>(object_model(cache_root, data_dir, name)));  // cached or analytic
    return object_index[name] = int(d.objects.size() - 1);
  };
  const FunctionalOptions hand_options = opt.representation.options();
  d.sets = run_targets_stage(cache_root, data_dir, grasp_file, [&](const std::string& n) { return d.objects[size_t(load(n))]->scale; },
                             false, hand_options);
  for (auto& s : d.sets)
    for (auto& on : s.objects) load(on);  // a cached target set never asked for the scales
  std::vector<std::string> names;
  for (auto& s : d.sets) names.push_back(s.hand);
  for (auto& r : run_hands_stage(cache_root, data_dir, names, hand_options, jobs)) d.tensors.push_back(std::move(r.tensors));
  for (auto& t : d.tensors) d.hands.push_back(model::make_hand_input(t, cfg));
  d.object_inputs.resize(d.objects.size());
  for (auto& [name, i] : object_index) {
    const object::ObjectModel& o = *d.objects[size_t(i)];
    d.object_inputs[size_t(i)] = model::make_object_input(*vq, model::strided_cloud(o.samples.points, vq->config().num_points),
                                                          o.scale, &o.sdf);
  }
  std::map<std::string, std::string> split;
  if (!data_dir.empty())
    for (auto& e : object::read_split(data_dir)) split[e.name] = e.split;
  for (auto& name : opt.val_objects) split[name] = "validate";
  d.train_by_hand.resize(d.sets.size());
  for (size_t h = 0; h < d.sets.size(); ++h)
    for (size_t g = 0; g < d.sets[h].targets.size(); ++g) {
      const std::string& on = d.sets[h].objects[size_t(d.sets[h].object_of[g])];
      Item it{int(h), object_index.at(on), &d.sets[h].targets[g]};
      (split.count(on) && split[on] == "validate" ? d.val : d.train_by_hand[h]).push_back(it);
    }
  std::vector<int> hands_with_data;
  int64_t n_train = 0;
  for (size_t h = 0; h < d.train_by_hand.size(); ++h)
    if (!d.train_by_hand[h].empty()) hands_with_data.push_back(int(h)), n_train += int64_t(d.train_by_hand[h].size());
  if (hands_with_data.empty()) fail_input(opt.grasps.string(), "no grasps on training objects");
  for (auto& h : d.hands) d.hand_ptrs.push_back(&h);
  for (auto& o : d.object_inputs) d.object_ptrs.push_back(&o);
  if (rank == 0) dist::barrier();

  // ---- model + optimiser (+ resume)
  model::FuncoModel* net;
  std::unique_ptr<model::FuncoModel> fresh;
  if (resumed) {
    net = resumed->model.get();
  } else {
    fresh = std::make_unique<model::FuncoModel>(cfg);
    net = fresh.get();
    if (init) {  // same architecture (checked above), so the parameter lists match one to one
      auto to = net->named_parameters(), from = init->model->named_parameters();
      for (size_t i = 0; i < to.size(); ++i) to[i].second.mutable_value() = from[i].second.value().clone();
    }
  }
  nn::Adam adam(net->named_parameters(), {.lr = cfg.lr});
  nn::StepLR sched_lr(adam, cfg.lr_step, cfg.lr_gamma);
  // The weight average (config `ema`): resumed from last.ckpt, else it starts from the initial weights.
  std::unique_ptr<nn::WeightEma> ema;
  if (cfg.ema > 0) {
    ema = std::make_unique<nn::WeightEma>(net->named_parameters(), cfg.ema);
    if (resumed && nn::has_weight_average(resumed->raw)) nn::load_weight_average(resumed->raw, *ema, ckpt.string());
  }
  TrainResult res;
  res.checkpoint = ckpt;
  res.config = cfg;
  res.representation = opt.representation;
  res.parameters = net->num_parameters();
  res.train_grasps = n_train;
  res.val_grasps = int64_t(d.val.size());
  if (resumed) {
    nn::load_optimizer(resumed->raw, adam, ckpt.string());
    for (auto& e : resumed->meta.at("history")) res.history.push_back(EpochLog::from_json(e));
    res.start_epoch = resumed->meta.at("epoch").get<int64_t>();
  }
  // Where a warm-started run came from (kept across its resumes).
  const nlohmann::json init_meta = init ? nlohmann::json{{"checkpoint", opt.init.string()}, {"epochs", init->meta.value("epoch", 0)},
                                                         {"grasps", init->meta.value("grasps", std::string())}}
                                        : resumed ? resumed->meta.value("init", nlohmann::json()) : nlohmann::json();
  const model::Schedule sched(cfg);
  const int64_t K = d.hands[0].references;
  const int64_t steps = opt.steps_per_epoch > 0 ? opt.steps_per_epoch : (n_train + cfg.batch - 1) / cfg.batch;
  if (ranks > 1) {
    // Every rank must train on the same data from the same state: rank 0's inputs are checked, its state copied.
    struct Fingerprint {
      char grasps_hash[24] = {};
      int64_t train = 0, val = 0, parameters = 0, start_epoch = 0, steps = 0, objects = 0, hands = 0;
    } mine, root;
    std::snprintf(mine.grasps_hash, sizeof mine.grasps_hash, "%s", grasps_hash.c_str());
    mine.train = n_train, mine.val = int64_t(d.val.size()), mine.parameters = res.parameters, mine.start_epoch = res.start_epoch;
    mine.steps = steps, mine.objects = int64_t(d.objects.size()), mine.hands = int64_t(d.hands.size());
    root = mine;
    dist::broadcast(&root, sizeof root);
    if (std::memcmp(&root, &mine, sizeof root) != 0)
      fail_input(opt.grasps.string(), "rank " + std::to_string(rank) + " sees other inputs than rank 0 (grasp file " +
                                          mine.grasps_hash + " vs " + root.grasps_hash + ", " + std::to_string(mine.train) +
                                          " vs " + std::to_string(root.train) + " train grasps, resumed at epoch " +
                                          std::to_string(mine.start_epoch) + " vs " + std::to_string(root.start_epoch) +
                                          "); give every machine the same files and --out");
    for (auto [n, p] : adam.params()) broadcast_tensor(p.mutable_value());
    auto state = adam.state();
    for (auto& [n, t] : state) broadcast_tensor(t);
    adam.load_state(state, "rank 0's optimiser state");
    if (ema) {
      std::vector<Tensor> shadows;
      for (auto& t : ema->shadows()) shadows.push_back(t.clone());
      for (auto& t : shadows) broadcast_tensor(t);
      int64_t t = ema->steps();
      dist::broadcast(&t, sizeof t);
      ema->load(std::move(shadows), t, "rank 0's weight average");
    }
  }

  // Fixed validation rows: evenly strided held-out grasps × timesteps, fixed references and noise.
  std::vector<LossRow> val_rows;
  {
    nn::Rng vr(777);
    const int64_t want = std::min<int64_t>(opt.max_val_rows, int64_t(d.val.size()) * cfg.timesteps_per_grasp);
    for (int64_t i = 0; i < want; ++i) {
      const Item& it = d.val[size_t(i * int64_t(d.val.size()) / std::max<int64_t>(want, 1))];
      val_rows.push_back(make_row(d, it, vr.randint(cfg.T), int(vr.randint(d.hands[size_t(it.hand)].references))));
    }
  }
  nn::Rng val_noise_rng(778);
  Tensor val_eps = Tensor::randn({int64_t(val_rows.size()), kSlots, 6}, val_noise_rng);

  // Chunks of 64 rows; under mpirun each rank takes its contiguous part of the chunks, and the per-chunk values
  // (zero where another rank's) are summed over the ranks and then in chunk order: the one-process number exactly.
  auto validation_loss = [&] {
    if (val_rows.empty()) return double(NAN);
    nn::NoGradGuard ng;
    const int64_t chunk = 64, chunks = (int64_t(val_rows.size()) + chunk - 1) / chunk;
    std::vector<double> part_loss(size_t(chunks), 0.0);
    const auto [c0, c1] = dist::shard(chunks, rank, ranks);
    for (int64_t c = c0; c < c1; ++c) {
      const int64_t a = c * chunk, b = std::min<int64_t>(a + chunk, int64_t(val_rows.size()));
      std::vector<LossRow> part(val_rows.begin() + a, val_rows.begin() + b);
      part_loss[size_t(c)] =
          model::diffusion_loss(*net, sched, d.hand_ptrs, d.object_ptrs, part, val_eps.slice(0, a, b).contiguous()).total.item() *
          double(b - a);
    }
    dist::allreduce_sum(part_loss.data(), part_loss.size());
    double tot = 0;
    for (double v : part_loss) tot += v;
    return tot / double(val_rows.size());
  };

  if (std::getenv("FUNCO_PROFILE")) nn::set_profiling(true);
  for (int64_t epoch = res.start_epoch; epoch < cfg.epochs; ++epoch) {
    sched_lr.set_epoch(epoch);
    nn::Rng rng(cfg.seed * 1000003ull + uint64_t(epoch) * 7919ull + 1);
    EpochLog log;
    log.epoch = epoch + 1;
    log.lr = adam.lr();
    auto t0 = std::chrono::steady_clock::now();
    std::optional<Progress> bar;  // rank 0 reports for all
    if (rank == 0) bar.emplace("train epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), size_t(steps));
    for (int64_t s = 0; s < steps; ++s) {
      std::vector<LossRow> rows;
      for (int64_t g = 0; g < cfg.batch; ++g) {
        int h = hands_with_data[size_t(rng.randint(int64_t(hands_with_data.size())))];  // balanced over hands
        const Item& it = d.train_by_hand[size_t(h)][size_t(rng.randint(int64_t(d.train_by_hand[size_t(h)].size())))];
        for (int64_t j = 0; j < cfg.timesteps_per_grasp; ++j)
          rows.push_back(make_row(d, it, rng.randint(cfg.T), int(rng.randint(d.hands[size_t(h)].references))));
      }
      Tensor eps = Tensor::randn({int64_t(rows.size()), kSlots, 6}, rng);
      // Every rank draws the whole global batch (the same stream), then trains on its shard of it.
      const StepLoss L = train_step(*net, sched, d.hand_ptrs, d.object_ptrs, rows, eps, cfg.timesteps_per_grasp, adam,
                                    cfg.clip, ema.get(), rank, ranks);
      log.loss += L.total, log.wrist_t += L.wrist_t, log.wrist_r += L.wrist_r;
      log.other_t += L.other_t, log.other_r += L.other_r;
      log.penetration += L.penetration;
      log.contact += L.contact;
      if (bar) bar->tick();
    }
    if (bar) bar->finish();
    if (ranks > 1) {  // the same reduced gradients and the same arithmetic keep the ranks' weights identical: checked
      uint64_t h = weights_hash(adam.params()), root = h;
      dist::broadcast(&root, sizeof root);
      double differ = h != root ? 1.0 : 0.0;
      dist::allreduce_sum(&differ, 1);
      if (differ > 0)
        throw std::runtime_error("train: the weights of " + std::to_string(int(differ)) + " rank(s) differ from rank 0's after epoch " +
                                 std::to_string(epoch + 1));
    }
    for (double* v : {&log.loss, &log.wrist_t, &log.wrist_r, &log.other_t, &log.other_r, &log.penetration, &log.contact})
      *v /= double(steps);
    log.val_loss = validation_loss();
    if (ema) {  // the same rows on the weight average
      ema->swap_with_weights();
      log.val_loss_ema = validation_loss();
      ema->swap_with_weights();
    }
    log.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log.rows_per_second = double(steps * cfg.batch * cfg.timesteps_per_grasp) / log.seconds;
    res.history.push_back(log);
    if (rank > 0) continue;  // rank 0 alone writes the run directory and reports
    nlohmann::json hist = nlohmann::json::array();
    for (auto& e : res.history) hist.push_back(e.to_json());
    nlohmann::json meta = {{"epoch", epoch + 1}, {"history", hist}, {"grasps", opt.grasps.string()},
                           {"grasps_hash", grasps_hash}, {"references", K}};
    if (!init_meta.is_null()) meta["init"] = init_meta;
    const model::Representation& rep = opt.representation;
    model::save_funco_checkpoint(ckpt, *net, *vq, &adam, meta, ema.get(), rep);  // atomic
    if (opt.keep_epochs) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "epoch_%03d", int(epoch + 1));
      const std::string name = buf;
      model::save_funco_checkpoint(opt.out / (name + ".ckpt"), *net, *vq, nullptr, meta, nullptr, rep);
      if (ema) {  // and the weight average at this epoch, as a plain model checkpoint
        ema->swap_with_weights();
        model::save_funco_checkpoint(opt.out / (name + ".ema.ckpt"), *net, *vq, nullptr, meta, nullptr, rep);
        ema->swap_with_weights();
      }
    }
    write_file_atomic(opt.out / "loss.csv", csv_text(res.history));
    write_png((opt.out / "loss.png").string(), loss_plot(res.history));
    if (std::getenv("FUNCO_PROFILE")) {  // per-op wall time of this epoch, largest first
      auto snap = nn::profile_snapshot();
      std::vector<std::pair<double, std::string>> ops;
      for (auto& [n, p] : snap) ops.emplace_back(p.seconds, n);
      std::sort(ops.rbegin(), ops.rend());
      for (size_t i = 0; i < ops.size() && i < 12; ++i) std::fprintf(stderr, "  %-24s %.3f s\n", ops[i].second.c_str(), ops[i].first);
      nn::profile_reset();
    }
    std::fprintf(stderr, "epoch %lld: loss %.4f (wrist t %.3f r %.3f, parts t %.3f r %.3f, pen %.4f, contact %.4f) val %.4f (ema %.4f)  %.1f s\n",
                 (long long)log.epoch, log.loss, log.wrist_t, log.wrist_r, log.other_t, log.other_r, log.penetration,
                 log.contact, log.val_loss, log.val_loss_ema, log.seconds);
  }
  return res;
}

}  // namespace funco
