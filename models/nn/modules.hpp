#pragma once
// Building blocks for models: a parameter registry with dotted names, Linear, LayerNorm, MLP,
// multi-head attention (additive bias + key mask) and Embedding.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "models/nn/ops.hpp"

namespace funco::nn {

using NamedParams = std::vector<std::pair<std::string, Var>>;

// Modules own their parameters as Vars (shared nodes) and register them and their children by name.
// Children are referenced by address, so modules are neither copyable nor movable: hold them as
// members or through unique_ptr.
class Module {
 public:
  Module() = default;
  Module(const Module&) = delete;
  Module& operator=(const Module&) = delete;
  virtual ~Module() = default;

  NamedParams named_parameters() const;  // "child.sub.weight", in registration order
  std::vector<Var> parameters() const;
  int64_t num_parameters() const;
  void zero_grad();

 protected:
  Var register_parameter(const std::string& name, Tensor init);
  void register_module(const std::string& name, Module& m);

 private:
  void collect(const std::string& prefix, NamedParams& out) const;
  NamedParams params_;
  std::vector<std::pair<std::string, Module*>> children_;
};

enum class Activation { None, ReLU, LeakyReLU, GELU, SiLU, Tanh, Sigmoid };
Var activate(const Var& x, Activation a);

class Linear : public Module {
 public:
  // PyTorch initialisation: U(−1/√in, 1/√in) for weight and bias.
  Linear(int64_t in, int64_t out, Rng& rng, bool bias = true);
  Var operator()(const Var& x) const { return linear(x, weight, bias); }
  Var weight, bias;  // [out, in], [out] (bias undefined when disabled)
};

class LayerNorm : public Module {
 public:
  explicit LayerNorm(int64_t dim, float eps = 1e-5f);
  Var operator()(const Var& x) const { return layer_norm(x, gamma, beta, eps_); }
  Var gamma, beta;

 private:
  float eps_;
};

// Linear layers dims[0] → dims[1] → … with `act` between them (and after the last when act_last).
class MLP : public Module {
 public:
  MLP(const std::vector<int64_t>& dims, Rng& rng, Activation act = Activation::ReLU, bool act_last = false);
  Var operator()(const Var& x) const;
  size_t depth() const { return layers_.size(); }

 private:
  std::vector<std::unique_ptr<Linear>> layers_;
  Activation act_;
  bool act_last_;
};

// Multi-head attention. query [B, Lq, D], context [B, Lk, Dc] → [B, Lq, D].
// bias: additive logits broadcastable to [B, H, Lq, Lk] (may be undefined, may need gradient);
// key_mask: [B, Lk] with 1 = attend, 0 = ignore (may be undefined).
class MultiHeadAttention : public Module {
 public:
  MultiHeadAttention(int64_t dim, int64_t heads, Rng& rng, int64_t context_dim = -1);
  Var operator()(const Var& query, const Var& context, const Var& bias = Var(), const Tensor& key_mask = Tensor()) const;
  int64_t heads() const { return heads_; }

 private:
  int64_t dim_, heads_;
  Linear q_, k_, v_, o_;
};

class Embedding : public Module {
 public:
  Embedding(int64_t count, int64_t dim, Rng& rng);  // N(0, 1) like PyTorch
  Var operator()(const Index& idx) const { return embedding(weight, idx); }
  Var weight;
};

}  // namespace funco::nn
