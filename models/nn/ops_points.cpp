// Point-set index ops (farthest-point sampling, kNN, ball query) and VQ nearest-code lookup.
#include <algorithm>
#include <limits>
#include <stdexcept>

#include "models/nn/kernels.hpp"
#include "models/nn/ops.hpp"

namespace funco::nn {

namespace {
struct Batched {
  int64_t B, N;
  bool batched;
  Tensor t;
};
Batched as_batched(const Tensor& p, const char* op, const char* what) {
  if (!((p.dim() == 2 || p.dim() == 3) && p.size(-1) == 3))
    throw std::invalid_argument(std::string(op) + ": " + what + " must be [N, 3] or [B, N, 3], got " + shape_str(p.shape()));
  Batched b{p.dim() == 3 ? p.size(0) : 1, p.size(-2), p.dim() == 3, p.contiguous()};
  return b;
}
inline float d2(const float* a, const float* b) {
  float x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return x * x + y * y + z * z;
}
}  // namespace

Index farthest_point_sample(const Tensor& points, int64_t m) {
  OpTimer t("farthest_point_sample");
  Batched P = as_batched(points, "farthest_point_sample", "points");
  if (m < 1 || m > P.N)
    throw std::invalid_argument("farthest_point_sample: cannot pick " + std::to_string(m) + " of " + std::to_string(P.N) + " points");
  std::vector<int64_t> out(size_t(P.B * m));
#pragma omp parallel for num_threads(num_threads()) schedule(static) if (P.B > 1)
  for (int64_t b = 0; b < P.B; ++b) {
    const float* p = P.t.data() + b * P.N * 3;
    std::vector<float> dist(size_t(P.N), std::numeric_limits<float>::infinity());
    int64_t cur = 0;
    for (int64_t s = 0; s < m; ++s) {
      out[size_t(b * m + s)] = cur;
      int64_t best = 0;
      float bd = -1;
      for (int64_t i = 0; i < P.N; ++i) {
        float d = std::min(dist[size_t(i)], d2(p + 3 * i, p + 3 * cur));
        dist[size_t(i)] = d;
        if (d > bd) {  // strict: ties keep the lowest index
          bd = d;
          best = i;
        }
      }
      cur = best;
    }
  }
  return P.batched ? Index({P.B, m}, out) : Index({m}, out);
}

Index knn(const Tensor& query, const Tensor& points, int64_t k) {
  OpTimer t("knn");
  Batched Q = as_batched(query, "knn", "query"), P = as_batched(points, "knn", "points");
  if (Q.batched != P.batched || Q.B != P.B)
    throw std::invalid_argument("knn: query " + shape_str(query.shape()) + " and points " + shape_str(points.shape()) + " batch differently");
  if (k < 1 || k > P.N) throw std::invalid_argument("knn: k = " + std::to_string(k) + " with " + std::to_string(P.N) + " points");
  std::vector<int64_t> out(size_t(Q.B * Q.N * k));
#pragma omp parallel for num_threads(num_threads()) schedule(static)
  for (int64_t qi = 0; qi < Q.B * Q.N; ++qi) {
    int64_t b = qi / Q.N;
    const float* q = Q.t.data() + qi * 3;
    const float* p = P.t.data() + b * P.N * 3;
    std::vector<std::pair<float, int64_t>> d(size_t(P.N));
    for (int64_t i = 0; i < P.N; ++i) d[size_t(i)] = {d2(q, p + 3 * i), i};
    std::partial_sort(d.begin(), d.begin() + k, d.end());  // pairs: ties broken by index
    for (int64_t j = 0; j < k; ++j) out[size_t(qi * k + j)] = d[size_t(j)].second;
  }
  return Q.batched ? Index({Q.B, Q.N, k}, out) : Index({Q.N, k}, out);
}

Index ball_query(const Tensor& query, const Tensor& points, float radius, int64_t k) {
  OpTimer t("ball_query");
  Batched Q = as_batched(query, "ball_query", "query"), P = as_batched(points, "ball_query", "points");
  if (Q.batched != P.batched || Q.B != P.B)
    throw std::invalid_argument("ball_query: query " + shape_str(query.shape()) + " and points " + shape_str(points.shape()) + " batch differently");
  if (k < 1 || P.N < 1) throw std::invalid_argument("ball_query: k must be >= 1 and points non-empty");
  const float r2 = radius * radius;
  std::vector<int64_t> out(size_t(Q.B * Q.N * k));
#pragma omp parallel for num_threads(num_threads()) schedule(static)
  for (int64_t qi = 0; qi < Q.B * Q.N; ++qi) {
    int64_t b = qi / Q.N;
    const float* q = Q.t.data() + qi * 3;
    const float* p = P.t.data() + b * P.N * 3;
    int64_t* o = out.data() + qi * k;
    int64_t cnt = 0, nearest = 0;
    float nd = std::numeric_limits<float>::infinity();
    for (int64_t i = 0; i < P.N && cnt < k; ++i) {
      float d = d2(q, p + 3 * i);
      if (d <= r2) o[cnt++] = i;
      if (d < nd) {
        nd = d;
        nearest = i;
      }
    }
    if (cnt == 0) o[cnt++] = nearest;
    for (int64_t j = cnt; j < k; ++j) o[j] = o[0];
  }
  return Q.batched ? Index({Q.B, Q.N, k}, out) : Index({Q.N, k}, out);
}

Var group_points(const Var& x, const Index& idx) {
  const bool batched = x.dim() == 3;
  if (!((x.dim() == 2 && idx.shape.size() == 2) || (batched && idx.shape.size() == 3 && idx.shape[0] == x.size(0))))
    throw std::invalid_argument("group_points: features " + shape_str(x.shape()) + " and index " + shape_str(idx.shape) +
                                " (expected [N, C] with [M, K], or [B, N, C] with [B, M, K])");
  const int64_t B = batched ? x.size(0) : 1, N = x.size(-2), C = x.size(-1);
  const int64_t per = idx.numel() / std::max<int64_t>(B, 1);
  std::vector<int64_t> flat(idx.data.size());
  for (size_t i = 0; i < flat.size(); ++i) {
    int64_t v = idx.data[i];
    if (v < 0 || v >= N)
      throw std::invalid_argument("group_points: index " + std::to_string(v) + " out of range [0, " + std::to_string(N) + ")");
    flat[i] = v + int64_t(i) / per * N;  // offset into the flattened batch
  }
  Shape os = idx.shape;
  os.push_back(C);
  return reshape(index_select(reshape(x, {B * N, C}), 0, Index({idx.numel()}, flat)), os);
}

Quantized vector_quantize(const Var& z, const Var& codebook) {
  OpTimer t("vector_quantize");
  if (codebook.dim() != 2 || z.dim() < 1 || z.size(-1) != codebook.size(1))
    throw std::invalid_argument("vector_quantize: z " + shape_str(z.shape()) + " vs codebook " + shape_str(codebook.shape()) +
                                " (expected [..., D] and [K, D])");
  const int64_t K = codebook.size(0), D = codebook.size(1);
  Tensor zc = z.value().contiguous(), cb = codebook.value().contiguous();
  const int64_t P = zc.numel() / std::max<int64_t>(D, 1);
  // ‖z − c‖² = ‖z‖² − 2 z·c + ‖c‖²; the ‖z‖² term does not change the argmin.
  Tensor dots = Tensor::empty({P, K});
  kern::gemm(false, true, P, K, D, -2.f, zc.data(), D, cb.data(), D, 0.f, dots.data(), K);
  std::vector<float> cn(static_cast<size_t>(K));
  for (int64_t k = 0; k < K; ++k) {
    double s = 0;
    for (int64_t j = 0; j < D; ++j) s += double(cb.data()[k * D + j]) * cb.data()[k * D + j];
    cn[size_t(k)] = float(s);
  }
  std::vector<int64_t> codes(static_cast<size_t>(P));
  for (int64_t p = 0; p < P; ++p) {
    const float* row = dots.data() + p * K;
    int64_t best = 0;
    float bd = row[0] + cn[0];
    for (int64_t k = 1; k < K; ++k)
      if (row[k] + cn[size_t(k)] < bd) {
        bd = row[k] + cn[size_t(k)];
        best = k;
      }
    codes[size_t(p)] = best;
  }
  Shape cs(zc.shape().begin(), zc.shape().end() - 1);
  Quantized q;
  q.codes = Index(cs, codes);
  q.quantized = embedding(codebook, q.codes);
  q.straight_through = z + detach(q.quantized - z);
  return q;
}

}  // namespace funco::nn
