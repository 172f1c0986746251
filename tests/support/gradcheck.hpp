#pragma once
// The one gradient-check harness every op test uses: analytic gradients from backward() against
// central finite differences of L = Σ W ⊙ f(inputs) for a fixed random W (accumulated in double).
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "models/nn/ops.hpp"

namespace funco::nn::test {

struct GradCheckOptions {
  float eps = 1e-2f;     // finite-difference step (float32: smaller steps drown in rounding)
  double atol = 2e-3;    // scaled by (1 + max |numeric grad|) of each input
  double rtol = 2e-2;
  std::vector<bool> check;  // which inputs to check (empty = all)
  uint64_t seed = 1234;     // for W
};

using LossFn = std::function<Var(const std::vector<Var>& inputs)>;

// Checks ∂L/∂input for every element of every checked input; the message names the op, the input,
// the element and both values.
::testing::AssertionResult gradcheck(const std::string& name, const LossFn& f, const std::vector<Tensor>& inputs,
                                     const GradCheckOptions& opt = {});

// Random test inputs.
Tensor rand_uniform(const Shape& s, uint64_t seed, float lo = -1.f, float hi = 1.f);
// Values with |x| in [lo, hi] and random sign: keeps inputs away from kinks (relu, abs, max ties).
Tensor rand_away_from_zero(const Shape& s, uint64_t seed, float lo = 0.1f, float hi = 1.f);
Tensor rand_positive(const Shape& s, uint64_t seed, float lo = 0.5f, float hi = 2.f);

// Reference linear in double: x [..., in] · Wᵀ + b for W [out, in], row-major [rows, out].
std::vector<double> reference_linear(const Tensor& x, const Tensor& W, const Tensor& b);

}  // namespace funco::nn::test

#define EXPECT_GRADCHECK(...) EXPECT_TRUE(::funco::nn::test::gradcheck(__VA_ARGS__))
