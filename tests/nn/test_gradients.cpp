// Every differentiable op through the one finite-difference harness (tests/support/gradcheck.hpp),
// including broadcast, masked, strided-view and near-singular (rotation near 0 / π) cases.
#include <cmath>

#include "models/nn/modules.hpp"
#include "tests/support/gradcheck.hpp"

using namespace funco::nn;
using namespace funco::nn::test;

TEST(NnGradCheckHarness, DetectsAWrongBackward) {
  // An op whose backward is off by a factor 2 must be rejected: the harness can fail.
  auto bad = [](const std::vector<Var>& x) {
    Tensor y = x[0].value().clone();
    return make_result("bad", y, {x[0]}, [](Node& n, const Tensor& g) { n.acc(0, g.clone()), n.acc(0, g.clone()); });
  };
  EXPECT_FALSE(gradcheck("bad", bad, {rand_uniform({3, 2}, 1)}));
  auto good = [](const std::vector<Var>& x) { return x[0] * 1.f; };
  EXPECT_GRADCHECK("identity", good, {rand_uniform({3, 2}, 1)});
}

TEST(NnGradients, BroadcastingArithmetic) {
  EXPECT_GRADCHECK("add", [](auto& x) { return x[0] + x[1]; }, {rand_uniform({3, 4}, 1), rand_uniform({4}, 2)});
  EXPECT_GRADCHECK("sub", [](auto& x) { return x[0] - x[1]; }, {rand_uniform({2, 1, 4}, 3), rand_uniform({3, 1}, 4)});
  EXPECT_GRADCHECK("mul", [](auto& x) { return x[0] * x[1]; }, {rand_uniform({2, 3, 1}, 5), rand_uniform({1, 3, 4}, 6)});
  EXPECT_GRADCHECK("div", [](auto& x) { return x[0] / x[1]; }, {rand_uniform({2, 3}, 7), rand_positive({2, 1}, 8)});
  EXPECT_GRADCHECK("scalar ops", [](auto& x) { return (2.f - x[0]) * 3.f + 1.f / (x[0] + 3.f); }, {rand_uniform({5}, 9)});
  EXPECT_GRADCHECK("broadcast_to", [](auto& x) { return broadcast_to(x[0], {2, 3, 4}); }, {rand_uniform({3, 1}, 10)});
  EXPECT_GRADCHECK("scalar tensor", [](auto& x) { return x[0] * x[1]; }, {rand_uniform({2, 2}, 11), rand_uniform({}, 12)});
}

TEST(NnGradients, UnaryFunctions) {
  Tensor any = rand_uniform({4, 3}, 20, -2.f, 2.f), pos = rand_positive({4, 3}, 21), kink = rand_away_from_zero({4, 3}, 22);
  EXPECT_GRADCHECK("exp", [](auto& x) { return exp(x[0]); }, {any});
  EXPECT_GRADCHECK("log", [](auto& x) { return log(x[0]); }, {pos});
  EXPECT_GRADCHECK("sqrt", [](auto& x) { return sqrt(x[0]); }, {pos});
  EXPECT_GRADCHECK("pow", [](auto& x) { return pow(x[0], 1.7f); }, {pos});
  EXPECT_GRADCHECK("square", [](auto& x) { return square(x[0]); }, {any});
  EXPECT_GRADCHECK("abs", [](auto& x) { return abs(x[0]); }, {kink});
  EXPECT_GRADCHECK("tanh", [](auto& x) { return tanh(x[0]); }, {any});
  EXPECT_GRADCHECK("sigmoid", [](auto& x) { return sigmoid(x[0]); }, {any});
  EXPECT_GRADCHECK("relu", [](auto& x) { return relu(x[0]); }, {kink});
  EXPECT_GRADCHECK("leaky_relu", [](auto& x) { return leaky_relu(x[0], 0.2f); }, {kink});
  EXPECT_GRADCHECK("silu", [](auto& x) { return silu(x[0]); }, {any});
  EXPECT_GRADCHECK("gelu", [](auto& x) { return gelu(x[0]); }, {any});
  EXPECT_GRADCHECK("neg", [](auto& x) { return -x[0]; }, {any});
}

TEST(NnGradients, ViewsAndJoins) {
  Tensor a = rand_uniform({2, 3, 4}, 30);
  EXPECT_GRADCHECK("reshape", [](auto& x) { return reshape(x[0], {4, -1}) * 1.5f; }, {a});
  EXPECT_GRADCHECK("permute", [](auto& x) { return permute(x[0], {2, 0, 1}) * x[1]; }, {a, rand_uniform({4, 2, 3}, 31)});
  EXPECT_GRADCHECK("transpose", [](auto& x) { return transpose(x[0], 0, 2) + 0.f; }, {a});
  EXPECT_GRADCHECK("slice", [](auto& x) { return slice(x[0], 1, 1, 3) * 2.f; }, {a});
  EXPECT_GRADCHECK("slice negative", [](auto& x) { return slice(x[0], -1, -3, -1) * 2.f; }, {a});
  EXPECT_GRADCHECK("unsqueeze/squeeze", [](auto& x) { return squeeze(unsqueeze(x[0], 1), 1) * x[0]; }, {a});
  EXPECT_GRADCHECK("concat", [](auto& x) { return concat({x[0], x[1] * 2.f, x[0]}, 1); },
                   {rand_uniform({2, 3, 2}, 32), rand_uniform({2, 1, 2}, 33)});
  EXPECT_GRADCHECK("stack", [](auto& x) { return stack({x[0], x[1]}, 2); }, {rand_uniform({2, 3}, 34), rand_uniform({2, 3}, 35)});
}

TEST(NnGradients, Reductions) {
  Tensor a = rand_uniform({3, 4, 5}, 40);
  EXPECT_GRADCHECK("sum all", [](auto& x) { return sum(x[0]); }, {a});
  EXPECT_GRADCHECK("sum dims", [](auto& x) { return sum(x[0], {0, 2}); }, {a});
  EXPECT_GRADCHECK("sum keepdim", [](auto& x) { return sum(x[0], {1}, true) * x[0]; }, {a});
  EXPECT_GRADCHECK("mean", [](auto& x) { return mean(x[0], {-1}) + mean(x[0]); }, {a});
  // Distinct values spaced by more than 2·eps so no FD step changes the argmax.
  Tensor d = Tensor::empty({3, 4, 5});
  Rng r(41);
  std::vector<int64_t> perm(60);
  for (int64_t i = 0; i < 60; ++i) perm[size_t(i)] = i;
  for (int64_t i = 59; i > 0; --i) std::swap(perm[size_t(i)], perm[size_t(r.randint(i + 1))]);
  for (int64_t i = 0; i < 60; ++i) d.data()[i] = 0.05f * float(perm[size_t(i)]);
  EXPECT_GRADCHECK("max", [](auto& x) { return max(x[0], 1); }, {d});
  EXPECT_GRADCHECK("min keepdim", [](auto& x) { return min(x[0], 2, true); }, {d});
  Tensor mask = Tensor::ones({3, 4, 1});
  mask.data()[1] = 0;  // one masked row; the fully masked pooling slot below gives 0
  Tensor m2 = Tensor::ones({3, 4, 5});
  for (int k = 0; k < 4; ++k) m2.data()[k * 5 + 0] = 0;
  EXPECT_GRADCHECK("max_pool masked", [mask](auto& x) { return max_pool(x[0], 1, mask); }, {d});
  EXPECT_GRADCHECK("max_pool fully masked slot", [m2](auto& x) { return max_pool(x[0], 1, m2); }, {d});
}

TEST(NnGradients, Matmul) {
  EXPECT_GRADCHECK("matmul 2d", [](auto& x) { return matmul(x[0], x[1]); }, {rand_uniform({3, 4}, 50), rand_uniform({4, 5}, 51)});
  EXPECT_GRADCHECK("matmul batched", [](auto& x) { return matmul(x[0], x[1]); },
                   {rand_uniform({2, 3, 4}, 52), rand_uniform({2, 4, 2}, 53)});
  EXPECT_GRADCHECK("matmul batch x matrix", [](auto& x) { return matmul(x[0], x[1]); },
                   {rand_uniform({2, 2, 3, 4}, 54), rand_uniform({4, 3}, 55)});
  EXPECT_GRADCHECK("matmul broadcast batch", [](auto& x) { return matmul(x[0], x[1]); },
                   {rand_uniform({2, 1, 3, 4}, 56), rand_uniform({1, 3, 4, 2}, 57)});
  EXPECT_GRADCHECK("matmul of views", [](auto& x) { return matmul(transpose(x[0], -1, -2), permute(x[1], {1, 0, 2})); },
                   {rand_uniform({3, 4, 2}, 58), rand_uniform({4, 3, 5}, 59)});
  EXPECT_GRADCHECK("linear", [](auto& x) { return linear(x[0], x[1], x[2]); },
                   {rand_uniform({2, 3, 4}, 60), rand_uniform({5, 4}, 61), rand_uniform({5}, 62)});
  EXPECT_GRADCHECK("linear no bias", [](auto& x) { return linear(x[0], x[1]); }, {rand_uniform({3, 4}, 63), rand_uniform({2, 4}, 64)});
}

TEST(NnGradients, SoftmaxAndNorm) {
  Tensor a = rand_uniform({2, 3, 5}, 70, -2.f, 2.f);
  Tensor mask = Tensor::ones({2, 1, 5});
  mask.data()[1] = 0;
  mask.data()[3] = 0;
  Tensor rowmask = Tensor::ones({2, 3, 5});
  for (int j = 0; j < 5; ++j) rowmask.data()[5 + j] = 0;  // one fully masked row → zeros
  EXPECT_GRADCHECK("softmax", [](auto& x) { return softmax(x[0]); }, {a});
  EXPECT_GRADCHECK("softmax dim 1", [](auto& x) { return softmax(x[0], 1); }, {a});
  EXPECT_GRADCHECK("softmax masked", [mask](auto& x) { return softmax(x[0], -1, mask); }, {a});
  EXPECT_GRADCHECK("softmax fully masked row", [rowmask](auto& x) { return softmax(x[0], -1, rowmask); }, {a});
  EXPECT_GRADCHECK("log_softmax", [](auto& x) { return log_softmax(x[0]); }, {a});
  EXPECT_GRADCHECK("log_softmax masked dim 0", [](auto& x) {
    Tensor m = Tensor::ones({2, 1, 1});
    m.data()[1] = 0;
    return log_softmax(x[0], 0, m); }, {a});
  EXPECT_GRADCHECK("layer_norm", [](auto& x) { return layer_norm(x[0], x[1], x[2]); },
                   {rand_uniform({3, 6}, 71), rand_uniform({6}, 72, 0.5f, 1.5f), rand_uniform({6}, 73)});
  EXPECT_GRADCHECK("mse", [](auto& x) { return mse(x[0], x[1]); }, {rand_uniform({3, 4}, 74), rand_uniform({3, 4}, 75)});
  Tensor mm = Tensor::ones({3, 1});
  mm.data()[2] = 0;
  EXPECT_GRADCHECK("masked_mse", [mm](auto& x) { return masked_mse(x[0], x[1], mm); },
                   {rand_uniform({3, 4}, 76), rand_uniform({3, 4}, 77)});
}

TEST(NnGradients, Indexing) {
  Tensor a = rand_uniform({3, 4, 2}, 80);
  Index gi({3, 2, 2}, {0, 3, 1, 1, 2, 2, 3, 0, 1, 0, 0, 3});
  EXPECT_GRADCHECK("gather", [gi](auto& x) { return gather(x[0], 1, gi); }, {a});
  Index si({3}, {2, 0, 2});
  EXPECT_GRADCHECK("index_select", [si](auto& x) { return index_select(x[0], 1, si); }, {a});
  Index sc({3, 4, 2}, {0, 1, 2, 0, 1, 1, 2, 2, 0, 0, 1, 2, 2, 1, 0, 0, 1, 1, 2, 2, 0, 1, 0, 2});
  EXPECT_GRADCHECK("scatter_add", [sc](auto& x) { return scatter_add(x[0], 1, sc, 3); }, {a});
  Index gp({2, 2, 3}, {0, 3, 3, 1, 2, 0, 4, 4, 0, 2, 1, 3});
  EXPECT_GRADCHECK("group_points batched", [gp](auto& x) { return group_points(x[0], gp); }, {rand_uniform({2, 5, 3}, 82)});
  Index gq({3, 2}, {1, 1, 0, 4, 2, 3});
  EXPECT_GRADCHECK("group_points", [gq](auto& x) { return group_points(x[0], gq); }, {rand_uniform({5, 2}, 83)});
  Index ei({2, 3}, {4, 0, 4, 1, 2, 3});
  EXPECT_GRADCHECK("embedding", [ei](auto& x) { return embedding(x[0], ei); }, {rand_uniform({5, 3}, 81)});
}

TEST(NnGradients, Geometry) {
  EXPECT_GRADCHECK("cross", [](auto& x) { return cross(x[0], x[1]); }, {rand_uniform({4, 3}, 90), rand_uniform({3}, 91)});
  GradCheckOptions fine;
  fine.eps = 1e-3f;
  EXPECT_GRADCHECK("axis_angle generic", [](auto& x) { return axis_angle_to_matrix(x[0]); }, {rand_uniform({5, 3}, 92, -2.f, 2.f)});
  EXPECT_GRADCHECK("axis_angle near zero", [](auto& x) { return axis_angle_to_matrix(x[0]); },
                   {rand_uniform({4, 3}, 93, -1e-4f, 1e-4f)}, fine);
  EXPECT_GRADCHECK("axis_angle at zero", [](auto& x) { return axis_angle_to_matrix(x[0]); }, {Tensor::zeros({1, 3})}, fine);
  // Rotation → axis-angle on valid rotations: generic, tiny and near-π angles.
  auto rot = [](Tensor aa) {
    NoGradGuard ng;
    return axis_angle_to_matrix(Var(aa)).value().clone();
  };
  Tensor generic = rand_uniform({4, 3}, 94, -1.5f, 1.5f);
  Tensor tiny = rand_uniform({2, 3}, 95, -1e-3f, 1e-3f);
  Tensor nearpi = Tensor::from({2, 3}, {3.0f, 0.2f, -0.1f, 0.f, -0.4f, 3.05f});
  GradCheckOptions r;
  r.eps = 1e-3f;
  EXPECT_GRADCHECK("matrix_to_axis_angle generic", [](auto& x) { return matrix_to_axis_angle(x[0]); }, {rot(generic)}, r);
  EXPECT_GRADCHECK("matrix_to_axis_angle tiny", [](auto& x) { return matrix_to_axis_angle(x[0]); }, {rot(tiny)}, r);
  EXPECT_GRADCHECK("matrix_to_axis_angle identity", [](auto& x) { return matrix_to_axis_angle(x[0]); },
                   {rot(Tensor::zeros({1, 3}))}, r);
  EXPECT_GRADCHECK("matrix_to_axis_angle near pi", [](auto& x) { return matrix_to_axis_angle(x[0]); }, {rot(nearpi)}, r);
  EXPECT_GRADCHECK("transform_points", [](auto& x) { return transform_points(axis_angle_to_matrix(x[0]), x[1], x[2]); },
                   {rand_uniform({2, 3}, 96), rand_uniform({2, 3}, 97), rand_uniform({2, 4, 3}, 98)});
}

TEST(NnGradients, GridSample) {
  Grid3 g;
  g.values = rand_uniform({4, 5, 6}, 100);
  g.origin = {-1.f, -0.5f, 0.f};
  g.voxel = 0.5f;
  // Points well inside cells (fractions in [0.2, 0.8]) so no FD step crosses a cell face.
  Tensor p = Tensor::empty({6, 3});
  Rng r(101);
  const int64_t n[3] = {4, 5, 6};
  for (int i = 0; i < 6; ++i)
    for (int a = 0; a < 3; ++a)
      p.data()[i * 3 + a] = g.origin[size_t(a)] + g.voxel * (float(r.randint(n[a] - 1)) + r.uniform(0.2f, 0.8f));
  GradCheckOptions o;
  o.eps = 1e-3f;
  EXPECT_GRADCHECK("grid_sample inside", [g](auto& x) { return grid_sample(g, x[0]); }, {p}, o);
  // Outside the grid: clamped axes have zero gradient, the others still vary.
  Tensor q = Tensor::from({2, 3}, {-3.f, 0.33f, 0.71f, 0.2f, 5.f, 1.1f});
  EXPECT_GRADCHECK("grid_sample clamped", [g](auto& x) { return grid_sample(g, x[0]); }, {q}, o);
}

TEST(NnGradients, VectorQuantizeCodebook) {
  // Quantised output is piecewise constant in z; its gradient goes to the selected codebook rows.
  Tensor z = Tensor::from({3, 2}, {0.9f, 0.1f, -1.1f, 0.0f, 0.05f, 1.0f});
  Tensor cb = Tensor::from({3, 2}, {1.f, 0.f, -1.f, 0.f, 0.f, 1.f});
  GradCheckOptions o;
  o.check = {false, true};
  EXPECT_GRADCHECK("vq codebook", [](auto& x) { return vector_quantize(x[0], x[1]).quantized; }, {z, cb}, o);
  // Codebook/commitment distance ‖q − z‖²: q is locally constant in z, so both gradients are exact.
  EXPECT_GRADCHECK("vq distance", [](auto& x) { return square(vector_quantize(x[0], x[1]).quantized - x[0]); }, {z, cb});
}

TEST(NnGradients, AttentionBlockWithBiasAndMask) {
  Rng rng(110);
  MultiHeadAttention mha(8, 2, rng, 6);
  Tensor mask = Tensor::ones({2, 4});
  mask.data()[3] = 0;
  mask.data()[5] = 0;
  GradCheckOptions o;
  o.eps = 5e-3f;
  EXPECT_GRADCHECK("attention", [&mha, mask](auto& x) { return mha(x[0], x[1], x[2], mask); },
                   {rand_uniform({2, 3, 8}, 111), rand_uniform({2, 4, 6}, 112), rand_uniform({2, 1, 3, 4}, 113)}, o);
}
