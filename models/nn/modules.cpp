#include "models/nn/modules.hpp"

#include <cmath>
#include <stdexcept>

namespace funco::nn {

Var Module::register_parameter(const std::string& name, Tensor init) {
  for (auto& [n, v] : params_)
    if (n == name) throw std::logic_error("Module: parameter '" + name + "' registered twice");
  Var v(std::move(init), true);
  params_.emplace_back(name, v);
  return v;
}

void Module::register_module(const std::string& name, Module& m) { children_.emplace_back(name, &m); }

void Module::collect(const std::string& prefix, NamedParams& out) const {
  for (auto& [n, v] : params_) out.emplace_back(prefix + n, v);
  for (auto& [n, m] : children_) m->collect(prefix + n + ".", out);
}

NamedParams Module::named_parameters() const {
  NamedParams out;
  collect("", out);
  return out;
}

std::vector<Var> Module::parameters() const {
  std::vector<Var> out;
  for (auto& [n, v] : named_parameters()) out.push_back(v);
  return out;
}

int64_t Module::num_parameters() const {
  int64_t n = 0;
  for (auto& [name, v] : named_parameters()) n += v.numel();
  return n;
}

void Module::zero_grad() {
  for (auto& [n, v] : named_parameters()) {
    Var h = v;
    h.zero_grad();
  }
}

Var activate(const Var& x, Activation a) {
  switch (a) {
    case Activation::None: return x;
    case Activation::ReLU: return relu(x);
    case Activation::LeakyReLU: return leaky_relu(x);
    case Activation::GELU: return gelu(x);
    case Activation::SiLU: return silu(x);
    case Activation::Tanh: return tanh(x);
    case Activation::Sigmoid: return sigmoid(x);
  }
  return x;
}

Linear::Linear(int64_t in, int64_t out, Rng& rng, bool has_bias) {
  if (in < 1 || out < 1) throw std::invalid_argument("Linear: sizes must be positive, got " + std::to_string(in) + " → " + std::to_string(out));
  float bound = 1.f / std::sqrt(float(in));
  weight = register_parameter("weight", Tensor::uniform({out, in}, rng, -bound, bound));
  if (has_bias) bias = register_parameter("bias", Tensor::uniform({out}, rng, -bound, bound));
}

LayerNorm::LayerNorm(int64_t dim, float eps) : eps_(eps) {
  gamma = register_parameter("weight", Tensor::ones({dim}));
  beta = register_parameter("bias", Tensor::zeros({dim}));
}

MLP::MLP(const std::vector<int64_t>& dims, Rng& rng, Activation act, bool act_last) : act_(act), act_last_(act_last) {
  if (dims.size() < 2) throw std::invalid_argument("MLP: needs at least input and output sizes");
  for (size_t i = 0; i + 1 < dims.size(); ++i) {
    layers_.push_back(std::make_unique<Linear>(dims[i], dims[i + 1], rng));
    register_module(std::to_string(i), *layers_.back());
  }
}

Var MLP::operator()(const Var& x) const {
  Var h = x;
  for (size_t i = 0; i < layers_.size(); ++i) {
    h = (*layers_[i])(h);
    if (i + 1 < layers_.size() || act_last_) h = activate(h, act_);
  }
  return h;
}

MultiHeadAttention::MultiHeadAttention(int64_t dim, int64_t heads, Rng& rng, int64_t context_dim)
    : dim_(dim),
      heads_(heads),
      q_(dim, dim, rng),
      k_(context_dim > 0 ? context_dim : dim, dim, rng),
      v_(context_dim > 0 ? context_dim : dim, dim, rng),
      o_(dim, dim, rng) {
  if (heads < 1 || dim % heads != 0)
    throw std::invalid_argument("MultiHeadAttention: dim " + std::to_string(dim) + " not divisible by " + std::to_string(heads) + " heads");
  register_module("q", q_);
  register_module("k", k_);
  register_module("v", v_);
  register_module("o", o_);
}

Var MultiHeadAttention::operator()(const Var& query, const Var& context, const Var& bias, const Tensor& key_mask) const {
  if (query.dim() != 3 || context.dim() != 3 || query.size(0) != context.size(0) || query.size(2) != dim_)
    throw std::invalid_argument("MultiHeadAttention: query " + shape_str(query.shape()) + ", context " +
                                shape_str(context.shape()) + " (expected [B, Lq, " + std::to_string(dim_) + "], [B, Lk, Dc])");
  const int64_t B = query.size(0), Lq = query.size(1), Lk = context.size(1), H = heads_, dh = dim_ / heads_;
  // [B, L, D] → [B, H, L, dh] as strided views (matmul reads them without copying).
  auto heads_view = [&](const Var& x, int64_t L) { return permute(reshape(x, {B, L, H, dh}), {0, 2, 1, 3}); };
  Var q = heads_view(q_(query), Lq), k = heads_view(k_(context), Lk), v = heads_view(v_(context), Lk);
  Var logits = matmul(q, transpose(k, -1, -2)) * (1.f / std::sqrt(float(dh)));
  if (bias.defined()) logits = logits + bias;
  Tensor mask;
  if (key_mask.defined()) {
    if (key_mask.shape() != Shape{B, Lk})
      throw std::invalid_argument("MultiHeadAttention: key_mask " + shape_str(key_mask.shape()) + ", expected " +
                                  shape_str({B, Lk}));
    mask = key_mask.reshape({B, 1, 1, Lk});
  }
  Var attn = softmax(logits, -1, mask);
  Var out = permute(matmul(attn, v), {0, 2, 1, 3});  // [B, Lq, H, dh]
  return o_(reshape(out, {B, Lq, dim_}));
}

Embedding::Embedding(int64_t count, int64_t dim, Rng& rng) {
  weight = register_parameter("weight", Tensor::randn({count, dim}, rng));
}

}  // namespace funco::nn
