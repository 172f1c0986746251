#include "tests/support/gradcheck.hpp"

#include <cmath>
#include <sstream>

namespace funco::nn::test {

namespace {
double weighted_sum(const Tensor& out, const Tensor& w) {
  Tensor o = out.contiguous();
  double s = 0;
  for (int64_t i = 0; i < o.numel(); ++i) s += double(o.data()[i]) * double(w.data()[i]);
  return s;
}
}  // namespace

::testing::AssertionResult gradcheck(const std::string& name, const LossFn& f, const std::vector<Tensor>& inputs,
                                     const GradCheckOptions& opt) {
  std::vector<Tensor> work;
  for (auto& t : inputs) work.push_back(t.clone());
  // Analytic pass.
  std::vector<Var> vars;
  for (auto& t : work) vars.emplace_back(t, true);
  Var out = f(vars);
  Rng rng(opt.seed);
  Tensor W = Tensor::randn(out.shape(), rng);
  if (!out.requires_grad()) return ::testing::AssertionFailure() << name << ": output does not require grad";
  out.backward(W);
  std::vector<Tensor> analytic;
  for (auto& v : vars) analytic.push_back(v.grad().defined() ? v.grad().contiguous() : Tensor::zeros(v.shape()));

  // Numeric pass: perturb each element of the working copies in place (the Vars see no graph).
  auto eval = [&] {
    NoGradGuard ng;
    std::vector<Var> cv;
    for (auto& t : work) cv.emplace_back(t, false);
    return weighted_sum(f(cv).value(), W);
  };
  for (size_t i = 0; i < work.size(); ++i) {
    if (!opt.check.empty() && (i >= opt.check.size() || !opt.check[i])) continue;
    const int64_t n = work[i].numel();
    std::vector<double> num(static_cast<size_t>(n));
    double scale = 0;
    for (int64_t j = 0; j < n; ++j) {
      float* p = work[i].data() + j;
      const float x0 = *p;
      *p = x0 + opt.eps;
      const float xp = *p;
      double lp = eval();
      *p = x0 - opt.eps;
      const float xm = *p;
      double lm = eval();
      *p = x0;
      num[size_t(j)] = (lp - lm) / (double(xp) - double(xm));
      scale = std::max(scale, std::fabs(num[size_t(j)]));
    }
    for (int64_t j = 0; j < n; ++j) {
      double a = analytic[i].data()[j], nm = num[size_t(j)];
      double tol = opt.atol * (1 + scale) + opt.rtol * std::fabs(nm);
      if (!(std::fabs(a - nm) <= tol))
        return ::testing::AssertionFailure() << name << ": d/d input " << i << " " << shape_str(work[i].shape())
                                             << " element " << j << ": analytic " << a << " vs numeric " << nm
                                             << " (tol " << tol << ")";
    }
  }
  return ::testing::AssertionSuccess();
}

Tensor rand_uniform(const Shape& s, uint64_t seed, float lo, float hi) {
  Rng r(seed);
  return Tensor::uniform(s, r, lo, hi);
}
Tensor rand_away_from_zero(const Shape& s, uint64_t seed, float lo, float hi) {
  Rng r(seed);
  Tensor t = Tensor::uniform(s, r, lo, hi);
  for (int64_t i = 0; i < t.numel(); ++i)
    if (r.uniform() < 0.5f) t.data()[i] = -t.data()[i];
  return t;
}
Tensor rand_positive(const Shape& s, uint64_t seed, float lo, float hi) { return rand_uniform(s, seed, lo, hi); }

std::vector<double> reference_linear(const Tensor& x, const Tensor& W, const Tensor& b) {
  const int64_t R = x.numel() / x.size(-1), I = W.size(1), O = W.size(0);
  std::vector<double> y(size_t(R * O));
  for (int64_t r = 0; r < R; ++r)
    for (int64_t o = 0; o < O; ++o) {
      double s = b.data()[o];
      for (int64_t i = 0; i < I; ++i) s += double(x.data()[r * I + i]) * W.data()[o * I + i];
      y[size_t(r * O + o)] = s;
    }
  return y;
}

}  // namespace funco::nn::test
