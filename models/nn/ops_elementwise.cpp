// Broadcasting binary ops and unary activations.
#include <Eigen/Core>
#include <cmath>
#include <stdexcept>
#include <unsupported/Eigen/SpecialFunctions>

#include "models/nn/kernels.hpp"
#include "models/nn/ops.hpp"

namespace funco::nn {

using kern::BinOp;

Var add(const Var& a, const Var& b) {
  OpTimer t("add");
  return make_result("add", kern::binary(BinOp::Add, a.value(), b.value(), "add"), {a, b},
                     [sa = a.shape(), sb = b.shape()](Node& n, const Tensor& g) {
                       if (n.parent_needs(0)) n.acc(0, kern::sum_to(g, sa));
                       if (n.parent_needs(1)) n.acc(1, kern::sum_to(g, sb));
                     });
}

Var sub(const Var& a, const Var& b) {
  OpTimer t("sub");
  return make_result("sub", kern::binary(BinOp::Sub, a.value(), b.value(), "sub"), {a, b},
                     [sa = a.shape(), sb = b.shape()](Node& n, const Tensor& g) {
                       if (n.parent_needs(0)) n.acc(0, kern::sum_to(g, sa));
                       if (n.parent_needs(1)) n.acc(1, kern::scale(kern::sum_to(g, sb), -1.f));
                     });
}

Var mul(const Var& a, const Var& b) {
  OpTimer t("mul");
  Tensor av = a.value(), bv = b.value();
  return make_result("mul", kern::binary(BinOp::Mul, av, bv, "mul"), {a, b}, [av, bv](Node& n, const Tensor& g) {
    if (n.parent_needs(0)) n.acc(0, kern::sum_to(kern::binary(BinOp::Mul, g, bv, "mul.bwd"), av.shape()));
    if (n.parent_needs(1)) n.acc(1, kern::sum_to(kern::binary(BinOp::Mul, g, av, "mul.bwd"), bv.shape()));
  });
}

Var div(const Var& a, const Var& b) {
  OpTimer t("div");
  Tensor av = a.value(), bv = b.value();
  Tensor out = kern::binary(BinOp::Div, av, bv, "div");
  return make_result("div", out, {a, b}, [av, bv, out](Node& n, const Tensor& g) {
    Tensor gq = kern::binary(BinOp::Div, g, bv, "div.bwd");  // g / b
    if (n.parent_needs(0)) n.acc(0, kern::sum_to(gq, av.shape()));
    if (n.parent_needs(1))  // −g·a/b² = −(g/b)·out
      n.acc(1, kern::scale(kern::sum_to(kern::binary(BinOp::Mul, gq, out, "div.bwd"), bv.shape()), -1.f));
  });
}

namespace {
using ArrC = Eigen::Map<const Eigen::ArrayXf>;
using ArrM = Eigen::Map<Eigen::ArrayXf>;
constexpr int64_t kChunk = 1 << 14;  // elements per work item: fixed, so results never depend on threads

// y = f(x) elementwise; backward gx = g·df(x, y). f and df build Eigen array expressions, which
// Eigen vectorises (exp, erf, tanh, logistic have AVX-512 packet versions).
template <class F, class DF>
Var unary(const char* name, const Var& a, F f, DF df) {
  OpTimer t(name);
  Tensor x = a.value().contiguous();
  Tensor y = Tensor::empty(x.shape());
  const int64_t n = x.numel(), chunks = (n + kChunk - 1) / kChunk;
  const float* px = x.data();
  float* py = y.data();
#pragma omp parallel for if (n >= (1 << 17)) num_threads(num_threads()) schedule(static)
  for (int64_t c = 0; c < chunks; ++c) {
    const int64_t b = c * kChunk, len = std::min(kChunk, n - b);
    ArrM(py + b, len) = f(ArrC(px + b, len));
  }
  return make_result(name, y, {a}, [x, y, df](Node& nd, const Tensor& g) {
    Tensor gc = g.contiguous();
    Tensor gx = Tensor::empty(x.shape());
    const int64_t n = x.numel(), chunks = (n + kChunk - 1) / kChunk;
    const float *px = x.data(), *py = y.data(), *pg = gc.data();
    float* po = gx.data();
#pragma omp parallel for if (n >= (1 << 17)) num_threads(num_threads()) schedule(static)
    for (int64_t c = 0; c < chunks; ++c) {
      const int64_t b = c * kChunk, len = std::min(kChunk, n - b);
      ArrM(po + b, len) = ArrC(pg + b, len) * df(ArrC(px + b, len), ArrC(py + b, len));
    }
    nd.acc(0, gx);
  });
}
}  // namespace

Var add_scalar(const Var& a, float s) {
  return unary("add_scalar", a, [s](const ArrC& x) { return x + s; },
               [](const ArrC& x, const ArrC&) { return Eigen::ArrayXf::Ones(x.size()); });
}
Var mul_scalar(const Var& a, float s) {
  return unary("mul_scalar", a, [s](const ArrC& x) { return x * s; },
               [s](const ArrC& x, const ArrC&) { return Eigen::ArrayXf::Constant(x.size(), s); });
}
Var rdiv_scalar(float s, const Var& a) {
  return unary("rdiv_scalar", a, [s](const ArrC& x) { return s / x; }, [](const ArrC& x, const ArrC& y) { return -y / x; });
}
Var neg(const Var& a) { return mul_scalar(a, -1.f); }
Var pow(const Var& a, float p) {
  return unary("pow", a, [p](const ArrC& x) { return x.pow(p); }, [p](const ArrC& x, const ArrC&) { return p * x.pow(p - 1.f); });
}
Var square(const Var& a) {
  return unary("square", a, [](const ArrC& x) { return x.square(); }, [](const ArrC& x, const ArrC&) { return 2.f * x; });
}
Var exp(const Var& a) {
  return unary("exp", a, [](const ArrC& x) { return x.exp(); }, [](const ArrC&, const ArrC& y) { return y; });
}
Var log(const Var& a) {
  return unary("log", a, [](const ArrC& x) { return x.log(); }, [](const ArrC& x, const ArrC&) { return x.inverse(); });
}
Var sqrt(const Var& a) {
  return unary("sqrt", a, [](const ArrC& x) { return x.sqrt(); }, [](const ArrC&, const ArrC& y) { return 0.5f / y; });
}
Var abs(const Var& a) {
  return unary("abs", a, [](const ArrC& x) { return x.abs(); }, [](const ArrC& x, const ArrC&) { return x.sign(); });
}
Var tanh(const Var& a) {
  return unary("tanh", a, [](const ArrC& x) { return x.tanh(); }, [](const ArrC&, const ArrC& y) { return 1.f - y.square(); });
}
Var sigmoid(const Var& a) {
  return unary("sigmoid", a, [](const ArrC& x) { return x.logistic(); }, [](const ArrC&, const ArrC& y) { return y * (1.f - y); });
}
Var relu(const Var& a) {
  return unary("relu", a, [](const ArrC& x) { return x.max(0.f); },
               [](const ArrC& x, const ArrC&) { return (x > 0.f).cast<float>(); });
}
Var leaky_relu(const Var& a, float slope) {
  return unary("leaky_relu", a, [slope](const ArrC& x) { return (x > 0.f).select(x, slope * x); },
               [slope](const ArrC& x, const ArrC&) { return (x > 0.f).select(Eigen::ArrayXf::Ones(x.size()), slope); });
}
Var silu(const Var& a) {
  return unary("silu", a, [](const ArrC& x) { return x * x.logistic(); },
               [](const ArrC& x, const ArrC&) {
                 Eigen::ArrayXf s = x.logistic();
                 return Eigen::ArrayXf(s * (1.f + x * (1.f - s)));
               });
}
namespace {
constexpr float kInvSqrt2 = 0.70710678118654752f, kInvSqrt2Pi = 0.39894228040143268f;
}
Var gelu(const Var& a) {
  return unary("gelu", a, [](const ArrC& x) { return 0.5f * x * (1.f + (x * kInvSqrt2).erf()); },
               [](const ArrC& x, const ArrC&) {
                 return 0.5f * (1.f + (x * kInvSqrt2).erf()) + x * kInvSqrt2Pi * (-0.5f * x.square()).exp();
               });
}

Var detach(const Var& a) { return Var(a.value(), false); }

Var broadcast_to(const Var& a, const Shape& shape) {
  OpTimer t("broadcast_to");
  return make_result("broadcast_to", kern::expand(a.value(), shape), {a},
                     [sa = a.shape()](Node& n, const Tensor& g) { n.acc(0, kern::sum_to(g, sa)); });
}

Var mse(const Var& a, const Var& b) { return mean(square(a - b)); }

Var masked_mse(const Var& a, const Var& b, const Tensor& mask) {
  Shape s = kern::broadcast_shapes(a.shape(), mask.shape(), "masked_mse");
  if (s != a.shape())
    throw std::invalid_argument("masked_mse: mask " + shape_str(mask.shape()) + " does not broadcast to " + shape_str(a.shape()));
  Tensor full = kern::expand(mask, a.shape());
  double cnt = 0;
  for (int64_t i = 0; i < full.numel(); ++i) cnt += full.data()[i];
  return sum(square(a - b) * Var(full)) / float(std::max(cnt, 1.0));
}

}  // namespace funco::nn
