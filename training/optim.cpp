#include "training/optim.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "models/nn/kernels.hpp"
#include "pipeline/core/error.hpp"

namespace funco::nn {

Rng& global_rng() {
  static Rng r(0x5EED);
  return r;
}
void manual_seed(uint64_t seed) { global_rng().seed(seed); }

Adam::Adam(NamedParams params, AdamOptions opt) : params_(std::move(params)), opt_(opt) {
  for (auto& [n, p] : params_) {
    m_.push_back(Tensor::zeros(p.shape()));
    v_.push_back(Tensor::zeros(p.shape()));
  }
}

void Adam::zero_grad() {
  for (auto& [n, p] : params_) p.zero_grad();
}

void Adam::step() {
  ++t_;
  const float b1 = opt_.beta1, b2 = opt_.beta2;
  const float c1 = 1.f - std::pow(b1, float(t_)), c2 = 1.f - std::pow(b2, float(t_));
  const float lr = opt_.lr, eps = opt_.eps, wd = opt_.weight_decay;
  const bool decoupled = opt_.decoupled;
  for (size_t i = 0; i < params_.size(); ++i) {
    Var& p = params_[i].second;
    if (!p.grad().defined()) continue;
    Tensor g = p.grad().contiguous();
    float* w = p.mutable_value().data();
    const float* pg = g.data();
    float *m = m_[i].data(), *v = v_[i].data();
    const int64_t n = p.numel();
#pragma omp parallel for if (n >= (1 << 16)) num_threads(num_threads()) schedule(static)
    for (int64_t j = 0; j < n; ++j) {
      float gj = pg[j];
      if (wd != 0.f && !decoupled) gj += wd * w[j];
      m[j] = b1 * m[j] + (1.f - b1) * gj;
      v[j] = b2 * v[j] + (1.f - b2) * gj * gj;
      float upd = (m[j] / c1) / (std::sqrt(v[j] / c2) + eps);
      if (wd != 0.f && decoupled) w[j] -= lr * wd * w[j];
      w[j] -= lr * upd;
    }
  }
}

std::vector<std::pair<std::string, Tensor>> Adam::state() const {
  std::vector<std::pair<std::string, Tensor>> s;
  s.emplace_back("step", Tensor::scalar(float(t_)));
  s.emplace_back("lr", Tensor::scalar(opt_.lr));
  for (size_t i = 0; i < params_.size(); ++i) {
    s.emplace_back("m." + params_[i].first, m_[i]);
    s.emplace_back("v." + params_[i].first, v_[i]);
  }
  return s;
}

void Adam::load_state(const std::vector<std::pair<std::string, Tensor>>& state, const std::string& where) {
  auto find = [&](const std::string& name) -> const Tensor& {
    for (auto& [n, t] : state)
      if (n == name) return t;
    fail_input(where, "optimizer state has no entry '" + name + "'");
  };
  t_ = int64_t(find("step").item());
  opt_.lr = find("lr").item();
  for (size_t i = 0; i < params_.size(); ++i)
    for (int k = 0; k < 2; ++k) {
      std::string name = (k ? "v." : "m.") + params_[i].first;
      const Tensor& t = find(name);
      if (t.shape() != params_[i].second.shape())
        fail_input(where, "optimizer entry '" + name + "' has shape " + shape_str(t.shape()) + ", expected " +
                              shape_str(params_[i].second.shape()));
      (k ? v_[i] : m_[i]) = t.clone();
    }
}

StepLR::StepLR(Adam& opt, int64_t step_size, float gamma) : opt_(opt), step_size_(step_size), gamma_(gamma), base_(opt.lr()) {
  if (step_size < 1) throw std::invalid_argument("StepLR: step_size must be >= 1");
}
void StepLR::step() { set_epoch(epoch_ + 1); }
void StepLR::set_epoch(int64_t e) {
  epoch_ = e;
  opt_.set_lr(base_ * std::pow(gamma_, float(e / step_size_)));
}

WeightEma::WeightEma(NamedParams params, float decay) : params_(std::move(params)), decay_(decay) {
  if (!(decay >= 0.f && decay < 1.f)) throw std::invalid_argument("WeightEma: decay must be in [0, 1)");
  for (auto& [n, p] : params_) shadow_.push_back(p.value().clone());
}

void WeightEma::update() {
  ++t_;
  const float d = std::min(decay_, float(1 + t_) / float(10 + t_));
  for (size_t i = 0; i < params_.size(); ++i) {
    const Tensor w = params_[i].second.value().contiguous();
    float* s = shadow_[i].data();
    const float* pw = w.data();
    for (int64_t j = 0, n = w.numel(); j < n; ++j) s[j] = d * s[j] + (1.f - d) * pw[j];
  }
}

void WeightEma::swap_with_weights() {
  for (size_t i = 0; i < params_.size(); ++i) {
    Tensor live = params_[i].second.value().clone();
    params_[i].second.mutable_value().copy_from(shadow_[i]);
    shadow_[i] = std::move(live);
  }
}

void WeightEma::load(std::vector<Tensor> shadows, int64_t steps, const std::string& where) {
  if (shadows.size() != params_.size())
    fail_input(where, "weight average has " + std::to_string(shadows.size()) + " tensors, the model " + std::to_string(params_.size()));
  for (size_t i = 0; i < params_.size(); ++i)
    if (shadows[i].shape() != params_[i].second.shape())
      fail_input(where, "weight average of '" + params_[i].first + "' has shape " + shape_str(shadows[i].shape()) + ", expected " +
                            shape_str(params_[i].second.shape()));
  shadow_ = std::move(shadows);
  t_ = steps;
}

std::vector<float> pack_gradients(const NamedParams& params, const std::vector<float>& extra) {
  size_t n = 0;
  for (auto& [name, p] : params) n += size_t(p.numel());
  std::vector<float> buf(n + params.size() + extra.size(), 0.f);
  size_t at = 0;
  for (size_t i = 0; i < params.size(); ++i) {
    const Var& p = params[i].second;
    if (p.grad().defined()) {
      const Tensor g = p.grad().contiguous();
      std::copy_n(g.data(), g.numel(), buf.data() + at);
      buf[n + i] = 1.f;
    }
    at += size_t(p.numel());
  }
  std::copy(extra.begin(), extra.end(), buf.begin() + std::ptrdiff_t(n + params.size()));
  return buf;
}

std::vector<float> unpack_gradients(const NamedParams& params, const std::vector<float>& buf, size_t extra) {
  size_t n = 0;
  for (auto& [name, p] : params) n += size_t(p.numel());
  if (buf.size() != n + params.size() + extra)
    throw std::invalid_argument("unpack_gradients: buffer of " + std::to_string(buf.size()) + " values, expected " +
                                std::to_string(n + params.size() + extra));
  size_t at = 0;
  for (size_t i = 0; i < params.size(); ++i) {
    Var p = params[i].second;
    if (buf[n + i] > 0.f) {
      Tensor g = Tensor::empty(p.shape());
      std::copy_n(buf.data() + at, p.numel(), g.data());
      p.mutable_grad() = std::move(g);
    } else {
      p.zero_grad();
    }
    at += size_t(p.numel());
  }
  return {buf.begin() + std::ptrdiff_t(n + params.size()), buf.end()};
}

float clip_grad_norm(const std::vector<Var>& params, float max_norm) {
  double s = 0;
  for (auto& p : params) {
    if (!p.grad().defined()) continue;
    Tensor g = p.grad().contiguous();
    for (int64_t i = 0; i < g.numel(); ++i) s += double(g.data()[i]) * g.data()[i];
  }
  const float norm = float(std::sqrt(s));
  if (norm > max_norm && norm > 0) {
    const float k = max_norm / (norm + 1e-6f);
    for (auto p : params)
      if (p.grad().defined()) p.mutable_grad() = kern::scale(p.grad(), k);
  }
  return norm;
}

}  // namespace funco::nn
