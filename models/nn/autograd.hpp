#pragma once
// Reverse-mode autograd graph on top of the raw Tensor layer. A Var is a shared handle to a Node
// holding the value, the accumulated gradient and (when recorded) the parents and a backward closure.
// backward() runs the closures in reverse topological order. Under NoGradGuard nothing is recorded.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "models/nn/tensor.hpp"

namespace funco::nn {

bool grad_enabled();
// RAII: disables graph recording in this thread (inference mode).
class NoGradGuard {
 public:
  NoGradGuard();
  ~NoGradGuard();
  NoGradGuard(const NoGradGuard&) = delete;
  NoGradGuard& operator=(const NoGradGuard&) = delete;

 private:
  bool prev_;
};

struct Node;
using NodePtr = std::shared_ptr<Node>;

struct Node {
  Tensor value;
  Tensor grad;  // undefined until something flows in
  bool requires_grad = false;
  uint64_t version = 0;  // bumped by Var::mutable_value() (in-place edits: optimisers, loading)
  const char* op = "leaf";
  std::vector<NodePtr> parents;
  // Receives d(loss)/d(value) and accumulates into the parents through acc().
  std::function<void(Node& self, const Tensor& gout)> backward;
  void acc(size_t parent, const Tensor& g);  // no-op when that parent needs no gradient
  bool parent_needs(size_t parent) const { return parents[parent]->requires_grad; }
};

class Var {
 public:
  Var() = default;
  Var(Tensor value, bool requires_grad = false);
  explicit Var(NodePtr n) : n_(std::move(n)) {}

  bool defined() const { return n_ != nullptr; }
  const Tensor& value() const { return n_->value; }
  Tensor& mutable_value() {  // for optimisers / loading: edit in place (through this, so caches see the edit)
    ++n_->version;
    return n_->value;
  }
  const Tensor& grad() const { return n_->grad; }
  Tensor& mutable_grad() { return n_->grad; }
  bool requires_grad() const { return n_ && n_->requires_grad; }
  void set_requires_grad(bool r) { n_->requires_grad = r; }
  const Shape& shape() const { return n_->value.shape(); }
  int64_t dim() const { return n_->value.dim(); }
  int64_t size(int64_t d) const { return n_->value.size(d); }
  int64_t numel() const { return n_->value.numel(); }
  float item() const { return n_->value.item(); }
  const char* op() const { return n_->op; }
  const NodePtr& node() const { return n_; }
  void zero_grad() { n_->grad = Tensor(); }

  // Back-propagates from this scalar (seed 1) or with an explicit seed of the same shape.
  void backward() const;
  void backward(const Tensor& seed) const;

 private:
  NodePtr n_;
};

// Builds the result Var of an op: records parents + closure only when grad mode is on and some
// input needs a gradient.
Var make_result(const char* op, Tensor value, std::vector<Var> inputs,
                std::function<void(Node& self, const Tensor& gout)> backward);

// The result of a scalar field sampled at points [..., 3] (out [...]) whose spatial gradient dout [..., 3] was
// computed in the forward pass: the backward pass scales dout by the incoming gradient.
Var make_field_result(const char* op, Tensor value, const Var& points, Tensor dout);

}  // namespace funco::nn
