#pragma once
// Differentiable ops on Var. Every op validates shapes and throws std::invalid_argument naming
// the op and the shapes involved. Masks are plain Tensors (1 = keep, 0 = masked), broadcastable
// to the input; index arguments are Index tensors (no gradient).
#include <array>
#include <vector>

#include "models/nn/autograd.hpp"

namespace funco::nn {

// ---- elementwise, broadcasting (numpy rules) ----
Var add(const Var& a, const Var& b);
Var sub(const Var& a, const Var& b);
Var mul(const Var& a, const Var& b);
Var div(const Var& a, const Var& b);
Var add_scalar(const Var& a, float s);
Var mul_scalar(const Var& a, float s);
Var neg(const Var& a);
Var pow(const Var& a, float p);  // a^p (a > 0 for non-integer p)
Var square(const Var& a);
Var exp(const Var& a);
Var log(const Var& a);
Var sqrt(const Var& a);
Var abs(const Var& a);
Var tanh(const Var& a);
Var sigmoid(const Var& a);
Var relu(const Var& a);
Var leaky_relu(const Var& a, float slope = 0.01f);
Var silu(const Var& a);
Var gelu(const Var& a);  // exact (erf) form
Var detach(const Var& a);  // same value, no gradient
Var broadcast_to(const Var& a, const Shape& shape);

inline Var operator+(const Var& a, const Var& b) { return add(a, b); }
inline Var operator-(const Var& a, const Var& b) { return sub(a, b); }
inline Var operator*(const Var& a, const Var& b) { return mul(a, b); }
inline Var operator/(const Var& a, const Var& b) { return div(a, b); }
inline Var operator-(const Var& a) { return neg(a); }
inline Var operator+(const Var& a, float s) { return add_scalar(a, s); }
inline Var operator+(float s, const Var& a) { return add_scalar(a, s); }
inline Var operator-(const Var& a, float s) { return add_scalar(a, -s); }
inline Var operator-(float s, const Var& a) { return add_scalar(neg(a), s); }
inline Var operator*(const Var& a, float s) { return mul_scalar(a, s); }
inline Var operator*(float s, const Var& a) { return mul_scalar(a, s); }
inline Var operator/(const Var& a, float s) { return mul_scalar(a, 1.f / s); }
Var rdiv_scalar(float s, const Var& a);  // s / a
inline Var operator/(float s, const Var& a) { return rdiv_scalar(s, a); }

// ---- shape / views ----
Var reshape(const Var& a, const Shape& shape);
Var permute(const Var& a, const std::vector<int64_t>& perm);
Var transpose(const Var& a, int64_t d0, int64_t d1);
Var slice(const Var& a, int64_t dim, int64_t start, int64_t end);
Var unsqueeze(const Var& a, int64_t dim);
Var squeeze(const Var& a, int64_t dim);
Var concat(const std::vector<Var>& xs, int64_t dim);
Var stack(const std::vector<Var>& xs, int64_t dim);

// ---- reductions (dims may be negative; empty dims = all) ----
Var sum(const Var& a);  // scalar
Var sum(const Var& a, std::vector<int64_t> dims, bool keepdim = false);
Var mean(const Var& a);
Var mean(const Var& a, std::vector<int64_t> dims, bool keepdim = false);
Var max(const Var& a, int64_t dim, bool keepdim = false);
Var min(const Var& a, int64_t dim, bool keepdim = false);
// PointNet max-pool over `dim`; entries where mask == 0 are ignored (all-masked → 0, no gradient).
Var max_pool(const Var& a, int64_t dim, const Tensor& mask = Tensor());

// ---- linear algebra ----
// [..., M, K] · [..., K, N] with broadcast batch dims; B may be 2-D. Views are used without copies.
Var matmul(const Var& a, const Var& b);
// x[..., in] · Wᵀ + b with W [out, in] (PyTorch layout), b [out] or undefined.
Var linear(const Var& x, const Var& W, const Var& b = Var());

// ---- normalisation / attention ----
Var softmax(const Var& a, int64_t dim = -1, const Tensor& mask = Tensor());      // masked → 0
Var log_softmax(const Var& a, int64_t dim = -1, const Tensor& mask = Tensor());  // masked → 0
Var layer_norm(const Var& x, const Var& gamma, const Var& beta, float eps = 1e-5f);  // over last dim

// ---- indexing ----
Var gather(const Var& a, int64_t dim, const Index& index);      // out[..j..] = a[..index[..j..]..]
Var index_select(const Var& a, int64_t dim, const Index& index);  // index 1-D
Var scatter_add(const Var& src, int64_t dim, const Index& index, int64_t dim_size);  // zeros + scatter
Var embedding(const Var& weight, const Index& index);  // weight [V, D] → index.shape + [D]
Tensor one_hot(const Index& index, int64_t n);

// ---- geometry ----
Var cross(const Var& a, const Var& b);            // over the last dim (size 3), broadcasting
Var axis_angle_to_matrix(const Var& v);           // [..., 3] → [..., 3, 3], Taylor branch near 0
Var matrix_to_axis_angle(const Var& R);           // [..., 3, 3] → [..., 3], stable near 0 and π
Var transform_points(const Var& R, const Var& t, const Var& p);  // p[..., P, 3]·Rᵀ + t[..., 3]

// Regular 3-D grid of float values (e.g. an SDF): value at index (i, j, k) sits at origin + voxel·(i, j, k).
struct Grid3 {
  Tensor values;  // [nx, ny, nz], contiguous
  std::array<float, 3> origin{0, 0, 0};
  float voxel = 1;
};
// Trilinear lookup at points [..., 3] → [...]; points outside are clamped to the grid (zero gradient
// along clamped axes). Gradient flows to the points only.
Var grid_sample(const Grid3& grid, const Var& points);

// ---- VQ-VAE nearest-code lookup ----
struct Quantized {
  Var quantized;         // codebook rows (gradient to the codebook)
  Var straight_through;  // z + detach(quantized − z): forward = quantized, gradient to z
  Index codes;           // z.shape[:-1]
};
Quantized vector_quantize(const Var& z, const Var& codebook);  // z [..., D], codebook [K, D]

// ---- point-set index ops (no gradient); points [N, 3] or [B, N, 3] ----
Index farthest_point_sample(const Tensor& points, int64_t m);  // starts at point 0 → [m] / [B, m]
Index knn(const Tensor& query, const Tensor& points, int64_t k);  // ascending distance → [M, k] / [B, M, k]
// First k points (by index) within radius; padded with the first hit; nearest point when none.
Index ball_query(const Tensor& query, const Tensor& points, float radius, int64_t k);

// Gathers rows of features x [N, C] / [B, N, C] by an index from knn/ball_query ([M, K] / [B, M, K])
// → [M, K, C] / [B, M, K, C], with gradient to x (PointNet++ grouping).
Var group_points(const Var& x, const Index& idx);

// ---- losses ----
Var mse(const Var& a, const Var& b);
// Σ mask·(a−b)² / max(Σ mask over elements, 1), mask broadcastable to a.
Var masked_mse(const Var& a, const Var& b, const Tensor& mask);

}  // namespace funco::nn
