#include "models/nn/autograd.hpp"

#include <stdexcept>
#include <unordered_set>

#include "models/nn/kernels.hpp"

namespace funco::nn {

namespace {
thread_local bool t_grad_enabled = true;
}

bool grad_enabled() { return t_grad_enabled; }
NoGradGuard::NoGradGuard() : prev_(t_grad_enabled) { t_grad_enabled = false; }
NoGradGuard::~NoGradGuard() { t_grad_enabled = prev_; }

Var::Var(Tensor value, bool requires_grad) : n_(std::make_shared<Node>()) {
  n_->value = std::move(value);
  n_->requires_grad = requires_grad;
}

void Node::acc(size_t i, const Tensor& g) {
  Node& p = *parents[i];
  if (!p.requires_grad) return;
  if (g.shape() != p.value.shape())
    throw std::logic_error(std::string("autograd: gradient of shape ") + shape_str(g.shape()) + " for input " +
                           std::to_string(i) + " of op '" + op + "' with value shape " + shape_str(p.value.shape()));
  if (!p.grad.defined()) {
    // Own the buffer only if nobody else can see it; otherwise copy so later in-place accumulation is safe.
    p.grad = g.is_contiguous() ? g : g.contiguous();
    if (p.grad.shares_buffer(value) || p.grad.use_count() > 2) p.grad = p.grad.clone();
  } else if (p.grad.use_count() == 1) {
    kern::add_inplace(p.grad, g);
  } else {
    p.grad = kern::binary(kern::BinOp::Add, p.grad, g, "grad_accumulate");
  }
}

Var make_result(const char* op, Tensor value, std::vector<Var> inputs,
                std::function<void(Node& self, const Tensor& gout)> backward) {
  auto n = std::make_shared<Node>();
  n->value = std::move(value);
  n->op = op;
  if (!grad_enabled()) return Var(n);
  bool any = false;
  for (auto& v : inputs) any = any || v.requires_grad();
  if (!any) return Var(n);
  n->requires_grad = true;
  n->parents.reserve(inputs.size());
  for (auto& v : inputs) {
    if (!v.defined()) throw std::logic_error(std::string(op) + ": undefined input");
    n->parents.push_back(v.node());
  }
  n->backward = std::move(backward);
  return Var(n);
}

void Var::backward() const {
  if (n_->value.numel() != 1)
    throw std::invalid_argument("backward: output of shape " + shape_str(n_->value.shape()) +
                                " is not a scalar; pass a seed gradient");
  backward(Tensor::full(n_->value.shape(), 1.f));
}

void Var::backward(const Tensor& seed) const {
  if (!n_->requires_grad) throw std::invalid_argument("backward: output does not require grad");
  if (seed.shape() != n_->value.shape())
    throw std::invalid_argument("backward: seed " + shape_str(seed.shape()) + " for output " + shape_str(n_->value.shape()));
  // Iterative DFS post-order = topological order (parents before children).
  std::vector<Node*> order;
  std::unordered_set<Node*> seen;
  std::vector<std::pair<Node*, size_t>> stack{{n_.get(), 0}};
  seen.insert(n_.get());
  while (!stack.empty()) {
    auto& [node, i] = stack.back();
    if (i < node->parents.size()) {
      Node* p = node->parents[i++].get();
      if (p->requires_grad && seen.insert(p).second) stack.push_back({p, 0});
    } else {
      order.push_back(node);
      stack.pop_back();
    }
  }
  {
    Node tmp;  // seed into the root via a one-parent shim so accumulation rules apply
    tmp.parents.push_back(n_);
    tmp.op = "seed";
    tmp.acc(0, seed);
  }
  for (auto it = order.rbegin(); it != order.rend(); ++it) {
    Node* node = *it;
    if (!node->backward || !node->grad.defined()) continue;
    Tensor g = std::move(node->grad);
    node->grad = Tensor();  // interior gradients are freed once propagated
    OpTimer timer(node->op, true);
    node->backward(*node, g);
  }
}

Var make_field_result(const char* op, Tensor value, const Var& points, Tensor dout) {
  const int64_t n = value.numel();
  return make_result(op, value, {points}, [dout, n](Node& nd, const Tensor& g0) {
    Tensor gc = g0.contiguous();
    Tensor gp = Tensor::empty(dout.shape());
    for (int64_t i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) gp.data()[3 * i + a] = gc.data()[i] * dout.data()[3 * i + a];
    nd.acc(0, gp);
  });
}

}  // namespace funco::nn
