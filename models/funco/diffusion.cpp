#include "models/funco/diffusion.hpp"

#include <cmath>
#include <functional>
#include <stdexcept>

namespace funco::model {

using namespace nn;

Schedule::Schedule(const FuncoConfig& cfg) {
  double ab = 1;
  for (int64_t t = 0; t < cfg.T; ++t) {
    double b = cfg.beta_start + (cfg.beta_end - cfg.beta_start) * double(t) / double(cfg.T - 1);
    ab *= 1 - b;
    beta.push_back(b);
    alpha_bar.push_back(ab);
  }
}

RowSpec row_spec(const LossRow& r, const ObjectInput& o) {
  RowSpec s;
  s.hand = r.hand, s.reference = r.reference;
  s.object = o.conditioning, s.centres = o.centres, s.scale = o.scale;
  return s;
}

namespace {

// Per-row local points [B, S, Q, 3] and weights [B, S·Q] of one of the hand's point sets.
void gather_points(const std::vector<const HandInput*>& hands, const std::vector<LossRow>& rows, bool region,
                   Tensor& pts, Tensor& w) {
  const int64_t B = int64_t(rows.size()), S = kSlots;
  const Tensor& first = region ? hands[0]->region : hands[0]->surface;
  const int64_t Q = first.size(1);
  pts = Tensor({B, S, Q, 3});
  w = Tensor({B, S * Q});
  for (int64_t b = 0; b < B; ++b) {
    const HandInput& h = *hands[size_t(rows[size_t(b)].hand)];
    const Tensor& p = region ? h.region : h.surface;
    const Tensor& pw = region ? h.region_w : h.surface_w;
    if (p.size(1) != Q) throw std::invalid_argument("diffusion_loss: hands with different loss point counts");
    std::copy_n(p.data(), S * Q * 3, pts.data() + b * S * Q * 3);
    for (int64_t i = 0; i < S * Q; ++i) w.data()[b * S * Q + i] = pw.data()[i] * h.valid.data()[i / Q];
  }
}

std::vector<SdfView> grids_of(const std::vector<const ObjectInput*>& objects, const std::vector<LossRow>& rows) {
  std::vector<SdfView> g;
  for (auto& r : rows) g.push_back(objects[size_t(r.object)]->sdf);
  return g;
}

Tensor row_tensor(const std::vector<LossRow>& rows, const Shape& shape, const std::function<float(const LossRow&)>& f) {
  Tensor t(shape);
  for (size_t b = 0; b < rows.size(); ++b) t.data()[b] = f(rows[b]);
  return t;
}

}  // namespace

Tensor contact_parts(const FuncoModel& model, const std::vector<const HandInput*>& hands,
                     const std::vector<const ObjectInput*>& objects, const std::vector<LossRow>& rows) {
  NoGradGuard ng;
  const int64_t B = int64_t(rows.size()), S = kSlots;
  Tensor x0({B, S, 6}), ref({B, S, 6}), mirror({B});
  for (int64_t b = 0; b < B; ++b) {
    const LossRow& r = rows[size_t(b)];
    const HandInput& h = *hands[size_t(r.hand)];
    std::copy(r.x0.begin(), r.x0.end(), x0.data() + b * S * 6);
    std::copy_n(h.ref.data() + int64_t(r.reference) * S * 6, S * 6, ref.data() + b * S * 6);
    mirror.data()[b] = h.right_handed ? -1.f : 1.f;
  }
  Tensor scale = row_tensor(rows, {B}, [&](const LossRow& r) { return objects[size_t(r.object)]->scale; });
  Tensor pts, w;
  gather_points(hands, rows, true, pts, w);
  const int64_t Q = pts.size(2);
  Tensor phi = sdf_lookup(parts_to_object(compose_poses(Var(x0), ref, scale), Var(pts), mirror), grids_of(objects, rows)).value();
  Tensor c({B, S});
  const float thr = model.config().contact_threshold;
  for (int64_t b = 0; b < B; ++b)
    for (int64_t s = 0; s < S; ++s)
      for (int64_t q = 0; q < Q; ++q) {
        int64_t i = b * S * Q + s * Q + q;
        if (w.data()[i] > 0 && std::abs(phi.data()[i]) < thr) c.data()[b * S + s] = 1;
      }
  return c;
}

LossScale loss_scale(const std::vector<const HandInput*>& hands, const std::vector<LossRow>& rows) {
  LossScale sc;
  sc.rows = int64_t(rows.size());
  for (auto& r : rows) {
    if (r.hand < 0 || r.hand >= int(hands.size())) throw std::invalid_argument("loss_scale: row hand index out of range");
    const float* v = hands[size_t(r.hand)]->valid.data();
    for (int64_t s = 0; s < kSlots; ++s) {
      sc.count[s == 0 ? 0 : 2] += 3.0 * v[s];
      sc.count[s == 0 ? 1 : 3] += 3.0 * v[s];
    }
  }
  return sc;
}

LossTerms diffusion_loss(const FuncoModel& model, const Schedule& sched, const std::vector<const HandInput*>& hands,
                         const std::vector<const ObjectInput*>& objects, const std::vector<LossRow>& rows,
                         const Tensor& eps_in, const LossScale* whole) {
  const FuncoConfig& cfg = model.config();
  const int64_t B = int64_t(rows.size()), S = kSlots;
  if (eps_in.shape() != Shape{B, S, 6}) throw std::invalid_argument("diffusion_loss: noise must be " + shape_str({B, S, 6}));
  std::vector<RowSpec> specs;
  std::vector<int64_t> ts;
  for (auto& r : rows) {
    if (r.t < 0 || r.t >= sched.T()) throw std::invalid_argument("diffusion_loss: timestep out of range");
    specs.push_back(row_spec(r, *objects[size_t(r.object)]));
    ts.push_back(r.t);
  }
  Conditioning cond = model.condition(hands, specs);
  // x_t = sqrt(ᾱ) x0 + sqrt(1 − ᾱ) ε on valid channels.
  Tensor eps = Tensor::empty({B, S, 6}), xt = Tensor::empty({B, S, 6}), eps_c = eps_in.contiguous();
  Tensor c1({B, 1, 1}), c2({B, 1, 1}), wt({B});
  for (int64_t b = 0; b < B; ++b) {
    double ab = sched.alpha_bar[size_t(rows[size_t(b)].t)];
    c1.data()[b] = float(std::sqrt(1 - ab));
    c2.data()[b] = float(1 / std::sqrt(ab));
    wt.data()[b] = float(ab * ab);
    for (int64_t i = 0; i < S * 6; ++i) {
      float v = cond.valid.data()[b * S + i / 6];
      float e = eps_c.data()[b * S * 6 + i] * v;
      eps.data()[b * S * 6 + i] = e;
      xt.data()[b * S * 6 + i] = float(std::sqrt(ab)) * rows[size_t(b)].x0[size_t(i)] * v + c1.data()[b] * e;
    }
  }
  Var eps_hat = model.denoise(Var(xt), ts, cond);
  // The four L_d blocks, each normalised by its own mask count.
  Tensor m[4] = {Tensor({B, S, 6}), Tensor({B, S, 6}), Tensor({B, S, 6}), Tensor({B, S, 6})};
  for (int64_t b = 0; b < B; ++b)
    for (int64_t s = 0; s < S; ++s)
      for (int c = 0; c < 6; ++c) {
        int block = (s == 0 ? 0 : 2) + (c < 3 ? 0 : 1);
        m[block].data()[(b * S + s) * 6 + c] = cond.valid.data()[b * S + s];
      }
  LossTerms L;
  Var target(eps);
  // masked_mse's sum over the mask, divided by the whole batch's count instead of this shard's.
  auto block = [&](int i) {
    return whole ? sum(square(eps_hat - target) * Var(m[i])) / float(std::max(whole->count[size_t(i)], 1.0))
                 : masked_mse(eps_hat, target, m[i]);
  };
  L.wrist_t = block(0);
  L.wrist_r = block(1);
  L.other_t = block(2);
  L.other_r = block(3);
  auto row_mean = [&](const Var& v) { return whole ? sum(v) / float(std::max<int64_t>(whole->rows, 1)) : mean(v); };
  L.total = L.wrist_t + L.wrist_r + L.other_t + L.other_r;
  if (cfg.lambda_p == 0 && cfg.lambda_c == 0) return L;
  // Geometric losses on the denoised arrangement x̂0 = (x_t − sqrt(1−ᾱ) ε̂) / sqrt(ᾱ), weighted by ᾱ².
  Var x0_hat = (Var(xt) - eps_hat * Var(c1)) * Var(c2);
  PartPoses poses = compose_poses(x0_hat, cond.ref, cond.scale);
  std::vector<SdfView> grids = grids_of(objects, rows);
  Tensor inv_scale = row_tensor(rows, {B}, [&](const LossRow& r) { return 1.f / objects[size_t(r.object)]->scale; });
  Var w_row{wt};
  Var geo;
  if (cfg.lambda_p > 0) {
    Tensor pts, w;
    gather_points(hands, rows, false, pts, w);
    Var phi = sdf_lookup(parts_to_object(poses, Var(pts), cond.mirror), grids);
    Var pen = sum(relu(-phi) * Var(w), {1}) * Var(inv_scale);  // [B], object-scale units
    L.penetration = row_mean(pen * w_row);
    geo = L.penetration * cfg.lambda_p;
  }
  if (cfg.lambda_c > 0) {
    Tensor pts, w;
    gather_points(hands, rows, true, pts, w);
    Tensor contact = contact_parts(model, hands, objects, rows);
    const int64_t Q = pts.size(2);
    for (int64_t i = 0; i < B * S * Q; ++i) w.data()[i] *= contact.data()[i / Q];
    Var phi = sdf_lookup(parts_to_object(poses, Var(pts), cond.mirror), grids);
    Var con = sum(abs(phi) * Var(w), {1}) * Var(inv_scale);
    L.contact = row_mean(con * w_row);
    geo = geo.defined() ? geo + L.contact * cfg.lambda_c : L.contact * cfg.lambda_c;
  }
  L.total = L.total + geo;
  return L;
}

std::vector<int64_t> ddim_timesteps(int64_t T, int64_t steps) {
  std::vector<int64_t> ts;
  for (int64_t i = steps - 1; i >= 0; --i) ts.push_back((i + 1) * T / steps - 1);
  return ts;
}

Tensor ddim_sample(const FuncoModel& model, const Schedule& sched, const Conditioning& cond, Rng& rng,
                   const SamplingOverrides& sampling) {
  NoGradGuard ng;
  const FuncoConfig& cfg = model.config();
  const double injected = sampling.noise_scale >= 0 ? sampling.noise_scale : cfg.noise_scale;
  const double eta = sampling.eta >= 0 ? sampling.eta : cfg.ddim_eta;
  const int64_t steps = sampling.steps > 0 ? sampling.steps : cfg.ddim_steps;
  if (steps > sched.T()) throw std::invalid_argument("ddim_sample: more DDIM steps than diffusion timesteps");
  const int64_t B = cond.rows(), S = kSlots, n = B * S * 6;
  Tensor x({B, S, 6});
  auto valid = [&](int64_t i) { return cond.valid.data()[i / 6]; };
  for (int64_t i = 0; i < n; ++i) x.data()[i] = rng.normal() * valid(i);
  std::vector<int64_t> ts = ddim_timesteps(sched.T(), steps);
  for (size_t k = 0; k < ts.size(); ++k) {
    const double ab = sched.alpha_bar[size_t(ts[k])], ab_prev = k + 1 < ts.size() ? sched.alpha_bar[size_t(ts[k + 1])] : 1.0;
    Tensor eps = model.denoise(Var(x), std::vector<int64_t>(size_t(B), ts[k]), cond).value().contiguous();
    const double sigma = eta * std::sqrt((1 - ab_prev) / (1 - ab)) * std::sqrt(1 - ab / ab_prev);
    const double dir = std::sqrt(std::max(1 - ab_prev - sigma * sigma, 0.0));
    Tensor next = Tensor::empty({B, S, 6});
    for (int64_t i = 0; i < n; ++i) {
      double x0 = (x.data()[i] - std::sqrt(1 - ab) * eps.data()[i]) / std::sqrt(ab);
      double z = k + 1 < ts.size() ? rng.normal() : 0.0;
      next.data()[i] = float((std::sqrt(ab_prev) * x0 + dir * eps.data()[i] + injected * sigma * z) * valid(i));
    }
    x = next;
  }
  return x;
}

}  // namespace funco::model
