// Tensor views, buffer reuse, forward values against independent computations, NaN/Inf propagation,
// shape errors, determinism across thread counts and the FLOP counter.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include <gmock/gmock.h>

#include "models/nn/kernels.hpp"
#include "models/nn/modules.hpp"
#include "tests/support/gradcheck.hpp"

using namespace funco::nn;
using namespace funco::nn::test;
using ::testing::AllOf;
using ::testing::HasSubstr;

TEST(NnTensor, ViewsShareStorage) {
  Tensor a = Tensor::arange(24).reshape({2, 3, 4});
  EXPECT_TRUE(a.is_contiguous());
  Tensor p = a.permute({2, 0, 1});
  EXPECT_TRUE(p.shares_buffer(a));
  EXPECT_FALSE(p.is_contiguous());
  EXPECT_EQ(p.shape(), (Shape{4, 2, 3}));
  EXPECT_FLOAT_EQ(p.at({3, 1, 2}), a.at({1, 2, 3}));
  Tensor s = a.slice(1, 1, 3);
  EXPECT_TRUE(s.shares_buffer(a));
  EXPECT_FLOAT_EQ(s.at({1, 0, 2}), a.at({1, 1, 2}));
  Tensor r = a.reshape({6, -1});
  EXPECT_TRUE(r.shares_buffer(a));
  EXPECT_EQ(r.shape(), (Shape{6, 4}));
  Tensor c = p.contiguous();
  EXPECT_FALSE(c.shares_buffer(a));
  auto v = c.to_vector();
  for (int64_t i = 0; i < 4; ++i)
    for (int64_t j = 0; j < 2; ++j)
      for (int64_t k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(v[size_t((i * 2 + j) * 3 + k)], a.at({j, k, i}));
  EXPECT_THROW(a.reshape({5, 5}), std::invalid_argument);
  EXPECT_THROW(a.slice(0, 1, 5), std::invalid_argument);
}

TEST(NnTensor, InferenceReusesBuffers) {
  Rng rng(1);
  MLP mlp({16, 32, 32, 4}, rng, Activation::GELU);
  Tensor x = Tensor::randn({8, 16}, rng);
  NoGradGuard ng;
  Var y0 = mlp(Var(x));
  EXPECT_FALSE(y0.requires_grad());
  EXPECT_TRUE(y0.node()->parents.empty());
  { Var warm = mlp(Var(x)); }
  uint64_t before = pool_stats().fresh_allocations;
  for (int i = 0; i < 20; ++i) {
    Var y = mlp(Var(x));
    ASSERT_EQ(y.value().to_vector(), y0.value().to_vector());
  }
  EXPECT_EQ(pool_stats().fresh_allocations, before) << "steady-state inference must not allocate new buffers";
}

TEST(NnEngine, MatmulMatchesNaive) {
  auto naive = [](const Tensor& A, const Tensor& B) {  // [b, m, k] · [b, k, n]
    int64_t b = A.size(0), m = A.size(1), k = A.size(2), n = B.size(2);
    Tensor C = Tensor::zeros({b, m, n});
    for (int64_t q = 0; q < b; ++q)
      for (int64_t i = 0; i < m; ++i)
        for (int64_t j = 0; j < n; ++j) {
          double s = 0;
          for (int64_t l = 0; l < k; ++l) s += double(A.at({q, i, l})) * B.at({q, l, j});
          C.data()[(q * m + i) * n + j] = float(s);
        }
    return C;
  };
  for (auto [b, m, k, n] : std::vector<std::array<int64_t, 4>>{{1, 3, 4, 5}, {3, 70, 90, 40}, {2, 130, 64, 200}, {1, 1, 300, 7}}) {
    Tensor A = rand_uniform({b, m, k}, uint64_t(m)), B = rand_uniform({b, k, n}, uint64_t(n));
    Tensor ref = naive(A, B);
    Tensor got = matmul(Var(A), Var(B)).value();
    Tensor viaT = matmul(Var(A), transpose(Var(B.transpose(1, 2).contiguous()), 1, 2)).value();
    for (int64_t i = 0; i < ref.numel(); ++i) {
      ASSERT_NEAR(got.data()[i], ref.data()[i], 1e-4 * std::sqrt(double(k))) << b << "x" << m << "x" << k << "x" << n;
      ASSERT_NEAR(viaT.data()[i], ref.data()[i], 1e-4 * std::sqrt(double(k)));
    }
  }
}

TEST(NnEngine, AttentionMatchesNaive) {
  Rng rng(3);
  const int64_t B = 2, Lq = 3, Lk = 5, D = 8, H = 2, dh = 4;
  MultiHeadAttention mha(D, H, rng);
  Tensor q = rand_uniform({B, Lq, D}, 4), c = rand_uniform({B, Lk, D}, 5), bias = rand_uniform({B, H, Lq, Lk}, 6);
  Tensor mask = Tensor::ones({B, Lk});
  mask.data()[1] = 0;
  mask.data()[Lk + 4] = 0;
  Tensor out = mha(Var(q), Var(c), Var(bias), mask).value();
  auto p = mha.named_parameters();  // q.weight, q.bias, k.weight, k.bias, v.*, o.*
  auto lin = reference_linear;
  auto Q = lin(q, p[0].second.value(), p[1].second.value()), K = lin(c, p[2].second.value(), p[3].second.value()),
       V = lin(c, p[4].second.value(), p[5].second.value());
  std::vector<double> ctx(size_t(B * Lq * D));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t h = 0; h < H; ++h)
      for (int64_t i = 0; i < Lq; ++i) {
        std::vector<double> w(static_cast<size_t>(Lk));
        double mx = -1e30, s = 0;
        for (int64_t j = 0; j < Lk; ++j) {
          double d = 0;
          for (int64_t e = 0; e < dh; ++e) d += Q[size_t((b * Lq + i) * D + h * dh + e)] * K[size_t((b * Lk + j) * D + h * dh + e)];
          w[size_t(j)] = d / 2.0 + bias.at({b, h, i, j});
          if (mask.at({b, j}) != 0) mx = std::max(mx, w[size_t(j)]);
        }
        for (int64_t j = 0; j < Lk; ++j) s += w[size_t(j)] = mask.at({b, j}) != 0 ? std::exp(w[size_t(j)] - mx) : 0.0;
        for (int64_t e = 0; e < dh; ++e) {
          double acc = 0;
          for (int64_t j = 0; j < Lk; ++j) acc += w[size_t(j)] / s * V[size_t((b * Lk + j) * D + h * dh + e)];
          ctx[size_t((b * Lq + i) * D + h * dh + e)] = acc;
        }
      }
  Tensor ctxT = Tensor::empty({B, Lq, D});
  for (size_t i = 0; i < ctx.size(); ++i) ctxT.data()[i] = float(ctx[i]);
  auto ref = lin(ctxT, p[6].second.value(), p[7].second.value());
  for (int64_t i = 0; i < out.numel(); ++i) EXPECT_NEAR(out.data()[i], ref[size_t(i)], 1e-5);
  // Masked keys cannot influence the output.
  Tensor c2 = c.clone();
  for (int64_t e = 0; e < D; ++e) c2.data()[1 * D + e] += 5.f;
  Tensor out2 = mha(Var(q), Var(c2), Var(bias), mask).value();
  for (int64_t i = 0; i < out.numel(); ++i) EXPECT_FLOAT_EQ(out.data()[i], out2.data()[i]);
}

TEST(NnEngine, LayerNormAndSoftmaxValues) {
  Tensor x = rand_uniform({4, 7}, 8, -3.f, 3.f);
  Tensor y = layer_norm(Var(x), Var(Tensor::ones({7})), Var(Tensor::zeros({7}))).value();
  for (int r = 0; r < 4; ++r) {
    double m = 0, v = 0;
    for (int j = 0; j < 7; ++j) m += y.at({r, j});
    for (int j = 0; j < 7; ++j) v += std::pow(y.at({r, j}) - m / 7, 2);
    EXPECT_NEAR(m / 7, 0, 1e-6);
    EXPECT_NEAR(v / 7, 1, 1e-3);
  }
  Tensor s = softmax(Var(x)).value(), ls = log_softmax(Var(x)).value();
  for (int r = 0; r < 4; ++r) {
    double t = 0;
    for (int j = 0; j < 7; ++j) {
      t += s.at({r, j});
      EXPECT_NEAR(std::log(s.at({r, j})), ls.at({r, j}), 1e-5);
    }
    EXPECT_NEAR(t, 1, 1e-6);
  }
}

TEST(NnEngine, RotationsMatchEigenAndRoundTrip) {
  Rng r(9);
  for (int i = 0; i < 50; ++i) {
    float scale = i < 10 ? 1e-6f : (i < 20 ? 1e-3f : 3.0f);
    Tensor v = Tensor::uniform({3}, r, -scale, scale);
    if (i >= 20) {  // angles in (0, π): generic, then near π
      Eigen::Vector3d a(r.uniform(-1, 1), r.uniform(-1, 1), r.uniform(-1, 1));
      a = a.normalized() * (i < 40 ? r.uniform(0.01f, 3.0f) : M_PI - 1e-3 * (i - 39));
      for (int k = 0; k < 3; ++k) v.data()[k] = float(a[k]);
    }
    Eigen::Vector3d ev(v.data()[0], v.data()[1], v.data()[2]);
    Eigen::Matrix3d E = ev.norm() > 0 ? Eigen::AngleAxisd(ev.norm(), ev.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
    Tensor R = axis_angle_to_matrix(Var(v)).value();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) ASSERT_NEAR(R.at({a, b}), E(a, b), 1e-6) << i;
    Tensor back = matrix_to_axis_angle(Var(R)).value();
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(back.data()[k], v.data()[k], i >= 40 ? 2e-3 : 1e-5 + 1e-5 * scale) << i;
  }
  Tensor Z = axis_angle_to_matrix(Var(Tensor::zeros({3}))).value();
  EXPECT_EQ(Z.to_vector(), (std::vector<float>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
}

TEST(NnEngine, GridSampleReproducesAffineFieldAndClamps) {
  Grid3 g;
  g.values = Tensor::empty({5, 4, 3});
  g.origin = {-1.f, 0.f, 2.f};
  g.voxel = 0.25f;
  auto f = [](float x, float y, float z) { return 2.f * x - 3.f * y + 0.5f * z + 1.f; };
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 3; ++k) g.values.data()[(i * 4 + j) * 3 + k] = f(-1.f + 0.25f * i, 0.25f * j, 2.f + 0.25f * k);
  Tensor p = Tensor::from({3, 3}, {-0.6f, 0.3f, 2.2f, -0.9f, 0.7f, 2.45f, 5.f, 0.1f, 2.1f});
  Var pv(p, true);
  Var s = grid_sample(g, pv);
  EXPECT_NEAR(s.value().data()[0], f(-0.6f, 0.3f, 2.2f), 1e-5);
  EXPECT_NEAR(s.value().data()[1], f(-0.9f, 0.7f, 2.45f), 1e-5);
  EXPECT_NEAR(s.value().data()[2], f(0.f, 0.1f, 2.1f), 1e-5);  // x clamped to the last plane (x = 0)
  sum(s).backward();
  Tensor gp = pv.grad();
  EXPECT_NEAR(gp.at({0, 0}), 2.f, 1e-4);
  EXPECT_NEAR(gp.at({0, 1}), -3.f, 1e-4);
  EXPECT_NEAR(gp.at({0, 2}), 0.5f, 1e-4);
  EXPECT_EQ(gp.at({2, 0}), 0.f);  // clamped axis
  EXPECT_NEAR(gp.at({2, 1}), -3.f, 1e-4);
}

TEST(NnEngine, PointSamplingMatchesBruteForce) {
  Tensor line = Tensor::zeros({10, 3});
  for (int i = 0; i < 10; ++i) line.data()[i * 3] = float(i);
  Index f = farthest_point_sample(line, 4);
  EXPECT_EQ(f.data, (std::vector<int64_t>{0, 9, 4, 2}));  // ties resolve to the lowest index
  Tensor pts = rand_uniform({2, 50, 3}, 11), q = rand_uniform({2, 7, 3}, 12);
  Index nn = knn(q, pts, 5);
  ASSERT_EQ(nn.shape, (Shape{2, 7, 5}));
  for (int b = 0; b < 2; ++b)
    for (int i = 0; i < 7; ++i) {
      std::vector<std::pair<double, int64_t>> d;
      for (int j = 0; j < 50; ++j) {
        double s = 0;
        for (int a = 0; a < 3; ++a) s += std::pow(double(q.at({b, i, a})) - pts.at({b, j, a}), 2);
        d.push_back({s, j});
      }
      std::sort(d.begin(), d.end());
      for (int k = 0; k < 5; ++k) EXPECT_EQ(nn.data[size_t((b * 7 + i) * 5 + k)], d[size_t(k)].second);
      Index bq = ball_query(q.slice(0, b, b + 1), pts.slice(0, b, b + 1), 0.5f, 4);
      std::vector<int64_t> within;
      for (int j = 0; j < 50 && within.size() < 4; ++j)
        if (std::sqrt(std::find_if(d.begin(), d.end(), [j](auto& e) { return e.second == j; })->first) <= 0.5) within.push_back(j);
      if (within.empty()) within.push_back(d[0].second);
      while (within.size() < 4) within.push_back(within[0]);
      for (int k = 0; k < 4; ++k) EXPECT_EQ(bq.data[size_t(i * 4 + k)], within[size_t(k)]);
    }
  // Grouping gathers the neighbours' coordinates.
  Tensor grouped = group_points(Var(pts), nn).value();
  ASSERT_EQ(grouped.shape(), (Shape{2, 7, 5, 3}));
  for (int b = 0; b < 2; ++b)
    for (int k = 0; k < 5; ++k)
      for (int a = 0; a < 3; ++a) EXPECT_EQ(grouped.at({b, 6, k, a}), pts.at({b, nn.data[size_t((b * 7 + 6) * 5 + k)], a}));
}

TEST(NnEngine, VectorQuantizeStraightThrough) {
  Tensor z = Tensor::from({2, 2}, {0.9f, 0.2f, -0.1f, 1.2f});
  Tensor cb = Tensor::from({3, 2}, {1.f, 0.f, -1.f, 0.f, 0.f, 1.f});
  Var zv(z, true), cv(cb, true);
  Quantized q = vector_quantize(zv, cv);
  EXPECT_EQ(q.codes.data, (std::vector<int64_t>{0, 2}));
  EXPECT_EQ(q.straight_through.value().to_vector(), (std::vector<float>{1, 0, 0, 1}));
  Tensor w = Tensor::from({2, 2}, {1, 2, 3, 4});
  sum(q.straight_through * Var(w)).backward();
  EXPECT_EQ(zv.grad().to_vector(), w.to_vector());  // identity gradient to z
  EXPECT_FALSE(cv.grad().defined());                // straight-through path skips the codebook
}

TEST(NnEngine, OneHotAndIndexErrors) {
  Tensor oh = one_hot(Index({3}, {2, 0, 1}), 3);
  EXPECT_EQ(oh.to_vector(), (std::vector<float>{0, 0, 1, 1, 0, 0, 0, 1, 0}));
  EXPECT_THAT([] { one_hot(Index({1}, {3}), 3); }, ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("one_hot")));
  Var a(Tensor::zeros({2, 3}));
  EXPECT_THAT([&] { index_select(a, 1, Index({1}, {7})); },
              ::testing::ThrowsMessage<std::invalid_argument>(AllOf(HasSubstr("index_select"), HasSubstr("7"))));
}

TEST(NnEngine, ShapeErrorsNameOpAndShapes) {
  Var a(Tensor::zeros({2, 3})), b(Tensor::zeros({4})), c(Tensor::zeros({4, 5}));
  auto throws = [](auto fn, std::vector<std::string> parts) {
    try {
      fn();
    } catch (const std::invalid_argument& e) {
      for (auto& p : parts) EXPECT_THAT(e.what(), HasSubstr(p));
      return;
    }
    ADD_FAILURE() << "no exception for " << parts[0];
  };
  throws([&] { add(a, b); }, {"add", "[2, 3]", "[4]"});
  throws([&] { mul(a, c); }, {"mul", "[2, 3]", "[4, 5]"});
  throws([&] { matmul(a, c); }, {"matmul", "[2, 3]", "[4, 5]"});
  throws([&] { linear(a, c); }, {"linear", "[2, 3]", "[4, 5]"});
  throws([&] { concat({a, c}, 0); }, {"concat", "[2, 3]", "[4, 5]"});
  throws([&] { layer_norm(a, b, b); }, {"layer_norm", "[2, 3]", "[4]"});
  throws([&] { softmax(a, -1, Tensor::ones({5})); }, {"softmax", "[5]", "[2, 3]"});
  throws([&] { cross(c, c); }, {"cross", "[4, 5]"});
  throws([&] { axis_angle_to_matrix(c); }, {"axis_angle_to_matrix", "[4, 5]"});
  throws([&] { sum(a, {2}); }, {"sum", "dim 2"});
  throws([&] { reshape(a, {4, 2}); }, {"reshape", "[2, 3]", "[4, 2]"});
  throws([&] { knn(Tensor::zeros({3, 2}), Tensor::zeros({4, 3}), 1); }, {"knn", "[3, 2]"});
  Rng r;
  MultiHeadAttention mha(8, 2, r);
  throws([&] { mha(Var(Tensor::zeros({1, 2, 8})), Var(Tensor::zeros({1, 3, 8})), Var(), Tensor::ones({1, 4})); },
         {"MultiHeadAttention", "key_mask", "[1, 4]"});
}

TEST(NnEngine, NanAndInfPropagate) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  Tensor x = Tensor::from({2, 3}, {1.f, nan, 2.f, 0.5f, 1.f, inf});
  Var v(x, true);
  auto isnan = [](const Tensor& t, int64_t i) { return std::isnan(t.contiguous().data()[i]); };
  EXPECT_TRUE(isnan((v + 1.f).value(), 1));
  EXPECT_TRUE(std::isinf((v * 2.f).value().data()[5]));
  EXPECT_TRUE(isnan(softmax(v).value(), 0));
  EXPECT_TRUE(isnan(max(v, 1).value(), 0));
  EXPECT_TRUE(isnan(layer_norm(v, Var(Tensor::ones({3})), Var(Tensor::zeros({3}))).value(), 2));
  Tensor m = matmul(v, Var(Tensor::ones({3, 2}))).value();
  EXPECT_TRUE(isnan(m, 0) && isnan(m, 1));
  EXPECT_TRUE(std::isinf(m.data()[2]));
  Tensor gpts = Tensor::from({1, 3}, {nan, 0.f, 0.f});
  Grid3 g{Tensor::zeros({2, 2, 2}), {0, 0, 0}, 1.f};
  EXPECT_TRUE(isnan(grid_sample(g, Var(gpts)).value(), 0));
  Var loss = sum(square(v));
  EXPECT_TRUE(std::isnan(loss.item()));
  loss.backward();
  EXPECT_TRUE(isnan(v.grad(), 1));
  EXPECT_TRUE(std::isinf(v.grad().data()[5]));
  EXPECT_FLOAT_EQ(v.grad().data()[0], 2.f);
}

TEST(NnEngine, DeterministicAcrossThreadCounts) {
  auto run = [](int threads) {
    set_num_threads(threads);
    Rng rng(21);
    MLP mlp({64, 256, 256, 8}, rng, Activation::SiLU);
    MultiHeadAttention mha(64, 4, rng);
    Tensor x = Tensor::randn({4, 96, 64}, rng);
    Var xv(x, true);
    Var y = mlp(mha(xv, xv));
    sum(square(y)).backward();
    std::vector<float> out = y.value().to_vector(), g = xv.grad().to_vector();
    out.insert(out.end(), g.begin(), g.end());
    for (auto& p : mlp.parameters()) {
      auto pg = p.grad().to_vector();
      out.insert(out.end(), pg.begin(), pg.end());
    }
    set_num_threads(0);
    return out;
  };
  std::vector<float> one = run(1), two = run(2);
  ASSERT_EQ(one.size(), two.size());
  EXPECT_TRUE(one == two) << "results must not depend on the number of threads";
}

TEST(NnEngine, FlopCounter) {
  reset_flop_count();
  Var a(rand_uniform({64, 32}, 1), true), w(rand_uniform({16, 32}, 2), true);
  Var y = linear(a, w);
  EXPECT_EQ(flop_count(), uint64_t(2 * 64 * 32 * 16));
  sum(y).backward();
  EXPECT_EQ(flop_count(), uint64_t(3 * 2 * 64 * 32 * 16));
  reset_flop_count();
  matmul(Var(rand_uniform({3, 5, 7}, 3)), Var(rand_uniform({3, 7, 2}, 4)));
  EXPECT_EQ(flop_count(), uint64_t(3 * 2 * 5 * 7 * 2));
}

TEST(NnEngine, GradientsAccumulateAndGraphRules) {
  Var x(Tensor::from({2}, {1.f, 2.f}), true);
  Var y = x * x + x;  // x used twice
  sum(y).backward();
  EXPECT_EQ(x.grad().to_vector(), (std::vector<float>{3.f, 5.f}));
  sum(x * 2.f).backward();  // leaf gradients accumulate across backward calls
  EXPECT_EQ(x.grad().to_vector(), (std::vector<float>{5.f, 7.f}));
  x.zero_grad();
  EXPECT_FALSE(x.grad().defined());
  {
    NoGradGuard ng;
    EXPECT_FALSE((x * 2.f).requires_grad());
  }
  EXPECT_TRUE((x * 2.f).requires_grad());
  EXPECT_THROW((x * 2.f).backward(), std::invalid_argument);  // not a scalar
  EXPECT_FALSE(detach(x).requires_grad());
}
