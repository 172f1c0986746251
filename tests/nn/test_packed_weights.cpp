// Packed parameter weights (models/nn/packed_weights.hpp): the linear op under a PackedWeights::Use scope
// against a double-precision reference, remainders of the 5-row and 32-column blocking, the FLOP count, and
// repacking after an in-place edit through mutable_value().
#include <gtest/gtest.h>

#include <cmath>

#include "models/nn/kernels.hpp"
#include "models/nn/modules.hpp"
#include "models/nn/packed_weights.hpp"
#include "tests/support/gradcheck.hpp"

using namespace funco::nn;
using funco::nn::test::reference_linear;

namespace {

double worst_error(const Tensor& y, const std::vector<double>& ref) {
  double w = 0;
  for (size_t i = 0; i < ref.size(); ++i) w = std::max(w, std::abs(double(y.data()[i]) - ref[i]));
  return w;
}

}  // namespace

TEST(PackedWeights, LinearMatchesTheReferenceAtEveryBlockRemainder) {
  if (!kern::packing_supported()) GTEST_SKIP() << "built without AVX-512: the linear op never packs";
  Rng rng(5);
  // rows: 25 (5 blocks), 7 (one block + 2 single rows), 1; columns: 1024, 70 (2 panels + 6), 8 (one partial panel);
  // inner: 256, 13 (geometry inputs), 1.
  for (auto [P, in, out] : std::vector<std::array<int64_t, 3>>{{25, 256, 1024}, {7, 13, 70}, {1, 64, 8}, {625, 1, 40}}) {
    Linear lin(in, out, rng);
    Tensor x = Tensor::randn({P, in}, rng);
    NoGradGuard ng;
    Tensor plain = lin(Var(x)).value().clone();
    PackedWeights cache;
    PackedWeights::Use use(cache);
    ASSERT_NE(PackedWeights::lookup(lin.weight), nullptr);
    reset_flop_count();
    Tensor packed = lin(Var(x)).value();
    EXPECT_EQ(flop_count(), uint64_t(2 * P * in * out)) << P << "x" << in << "x" << out;
    std::vector<double> ref = reference_linear(x, lin.weight.value(), lin.bias.value());
    const double tol = 1e-5 * std::sqrt(double(in)) * 4;
    EXPECT_LT(worst_error(packed, ref), tol) << P << "x" << in << "x" << out;
    EXPECT_LT(worst_error(plain, ref), tol) << P << "x" << in << "x" << out;
  }
}

TEST(PackedWeights, AnEditThroughMutableValueIsRepackedAndOnlyParametersArePacked) {
  if (!kern::packing_supported()) GTEST_SKIP() << "built without AVX-512: the linear op never packs";
  Rng rng(6);
  Linear lin(32, 48, rng);
  Tensor x = Tensor::randn({10, 32}, rng);
  NoGradGuard ng;
  PackedWeights cache;
  PackedWeights::Use use(cache);
  Tensor before = lin(Var(x)).value().clone();
  float* w = lin.weight.mutable_value().data();  // an optimiser step, in effect
  for (int64_t i = 0; i < lin.weight.numel(); ++i) w[i] *= 2.f;
  Tensor after = lin(Var(x)).value();
  const float* b = lin.bias.value().data();
  for (int64_t i = 0; i < 10; ++i)
    for (int64_t n = 0; n < 48; ++n)
      EXPECT_NEAR(after.data()[i * 48 + n] - b[n], 2.f * (before.data()[i * 48 + n] - b[n]), 1e-4f);
  // A computed (non-parameter) weight is never packed: its buffer may change between calls.
  EXPECT_EQ(PackedWeights::lookup(Var(lin.weight.value().clone())), nullptr);
  {
    PackedWeights other;
    PackedWeights::Use inner(other);  // scopes nest
    EXPECT_NE(PackedWeights::lookup(lin.weight), nullptr);
  }
  EXPECT_NE(PackedWeights::lookup(lin.weight), nullptr);
}

TEST(PackedWeights, NoCacheInUseMeansThePlainGemm) {
  Rng rng(7);
  Linear lin(16, 16, rng);
  EXPECT_EQ(PackedWeights::lookup(lin.weight), nullptr);
}
