// Geometry ops: cross product, axis-angle <-> rotation matrix, rigid transforms, trilinear grid lookup.
// The rotation maps are written once as templates and differentiated with forward-mode dual numbers
// (in double), so each branch's Jacobian is exact for the formula that branch evaluates.
#include <cmath>
#include <stdexcept>

#include "models/nn/kernels.hpp"
#include "models/nn/ops.hpp"

namespace funco::nn {

namespace {
template <int N>
struct Dual {
  double v = 0;
  double d[N] = {};
  Dual() = default;
  Dual(double x) : v(x) {}  // NOLINT: constants promote implicitly
};
template <int N> Dual<N> operator+(Dual<N> a, const Dual<N>& b) {
  a.v += b.v;
  for (int i = 0; i < N; ++i) a.d[i] += b.d[i];
  return a;
}
template <int N> Dual<N> operator-(Dual<N> a, const Dual<N>& b) {
  a.v -= b.v;
  for (int i = 0; i < N; ++i) a.d[i] -= b.d[i];
  return a;
}
template <int N> Dual<N> operator-(Dual<N> a) {
  a.v = -a.v;
  for (int i = 0; i < N; ++i) a.d[i] = -a.d[i];
  return a;
}
template <int N> Dual<N> operator*(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v * b.v);
  for (int i = 0; i < N; ++i) r.d[i] = a.d[i] * b.v + a.v * b.d[i];
  return r;
}
template <int N> Dual<N> operator/(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v / b.v);
  for (int i = 0; i < N; ++i) r.d[i] = (a.d[i] - r.v * b.d[i]) / b.v;
  return r;
}
template <int N> Dual<N> operator+(const Dual<N>& a, double b) { return a + Dual<N>(b); }
template <int N> Dual<N> operator+(double a, const Dual<N>& b) { return Dual<N>(a) + b; }
template <int N> Dual<N> operator-(const Dual<N>& a, double b) { return a - Dual<N>(b); }
template <int N> Dual<N> operator-(double a, const Dual<N>& b) { return Dual<N>(a) - b; }
template <int N> Dual<N> operator*(Dual<N> a, double b) {
  a.v *= b;
  for (int i = 0; i < N; ++i) a.d[i] *= b;
  return a;
}
template <int N> Dual<N> operator*(double a, const Dual<N>& b) { return b * a; }
template <int N> Dual<N> operator/(const Dual<N>& a, double b) { return a * (1.0 / b); }
template <int N> Dual<N> operator/(double a, const Dual<N>& b) { return Dual<N>(a) / b; }
template <int N> Dual<N> chain(const Dual<N>& a, double f, double df) {
  Dual<N> r(f);
  for (int i = 0; i < N; ++i) r.d[i] = df * a.d[i];
  return r;
}
template <int N> Dual<N> sqrt(const Dual<N>& a) {
  double s = std::sqrt(a.v);
  return chain(a, s, s > 0 ? 0.5 / s : 0.0);
}
template <int N> Dual<N> sin(const Dual<N>& a) { return chain(a, std::sin(a.v), std::cos(a.v)); }
template <int N> Dual<N> cos(const Dual<N>& a) { return chain(a, std::cos(a.v), -std::sin(a.v)); }
template <int N> Dual<N> atan2(const Dual<N>& y, const Dual<N>& x) {
  double r2 = x.v * x.v + y.v * y.v;
  Dual<N> r(std::atan2(y.v, x.v));
  for (int i = 0; i < N; ++i) r.d[i] = r2 > 0 ? (x.v * y.d[i] - y.v * x.d[i]) / r2 : 0.0;
  return r;
}
inline double sqrt(double x) { return std::sqrt(x); }
inline double sin(double x) { return std::sin(x); }
inline double cos(double x) { return std::cos(x); }
inline double atan2(double y, double x) { return std::atan2(y, x); }
inline double val(double x) { return x; }
template <int N> double val(const Dual<N>& x) { return x.v; }

// R = I + A·K + B·K², K = [v]×, with A = sin θ/θ, B = (1 − cos θ)/θ² and their Taylor series
// in θ² below θ = 1e-3 (so the gradient is exact at and near 0).
template <class T>
void rodrigues(const T v[3], T R[9]) {
  T t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  T A, B;
  if (val(t2) < 1e-6) {
    A = T(1.0) - t2 * (1.0 / 6.0) + t2 * t2 * (1.0 / 120.0);
    B = T(0.5) - t2 * (1.0 / 24.0) + t2 * t2 * (1.0 / 720.0);
  } else {
    T th = sqrt(t2);
    A = sin(th) / th;
    B = (T(1.0) - cos(th)) / t2;
  }
  const T &x = v[0], &y = v[1], &z = v[2];
  R[0] = T(1.0) - B * (y * y + z * z);
  R[1] = B * x * y - A * z;
  R[2] = B * x * z + A * y;
  R[3] = B * x * y + A * z;
  R[4] = T(1.0) - B * (x * x + z * z);
  R[5] = B * y * z - A * x;
  R[6] = B * x * z - A * y;
  R[7] = B * y * z + A * x;
  R[8] = T(1.0) - B * (x * x + y * y);
}

// Inverse map. θ = atan2(s, c) with w = vee(R − Rᵀ)/2, s = |w|, c = (tr R − 1)/2.
// Generic branch: v = (θ/s)·w, θ/s by a series in u = s²/c² when s is tiny. Near π (c < −0.95):
// axis from the symmetric part's dominant column, sign from w.
template <class T>
void log_rotation(const T R[9], T v[3]) {
  T w[3] = {(R[7] - R[5]) * 0.5, (R[2] - R[6]) * 0.5, (R[3] - R[1]) * 0.5};
  T c = (R[0] + R[4] + R[8] - T(1.0)) * 0.5;
  T s2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
  if (val(c) > -0.95) {
    T f;
    if (val(s2) < 1e-10 * val(c) * val(c)) {  // atan(s/c)/(s/c)/c, series to u²
      T u = s2 / (c * c);
      f = (T(1.0) - u * (1.0 / 3.0) + u * u * (1.0 / 5.0)) / c;
    } else {
      T s = sqrt(s2);
      f = atan2(s, c) / s;
    }
    for (int i = 0; i < 3; ++i) v[i] = f * w[i];
    return;
  }
  T S[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) S[i * 3 + j] = (R[i * 3 + j] + R[j * 3 + i]) * 0.5 - (i == j ? c : T(0.0));
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (val(S[i * 3 + i]) > val(S[k * 3 + k])) k = i;
  T col[3] = {S[0 * 3 + k], S[1 * 3 + k], S[2 * 3 + k]};
  T n = sqrt(col[0] * col[0] + col[1] * col[1] + col[2] * col[2]);
  double dot = val(col[0]) * val(w[0]) + val(col[1]) * val(w[1]) + val(col[2]) * val(w[2]);
  T th = atan2(sqrt(s2), c);
  T scale = th / n;
  if (dot < 0) scale = -scale;
  for (int i = 0; i < 3; ++i) v[i] = scale * col[i];
}

Tensor cross_k(const Tensor& a, const Tensor& b) {
  Tensor out = Tensor::empty(a.shape());
  const int64_t n = a.numel() / 3;
  const float *pa = a.data(), *pb = b.data();
  float* po = out.data();
  for (int64_t i = 0; i < n; ++i) {
    const float *x = pa + 3 * i, *y = pb + 3 * i;
    float* o = po + 3 * i;
    o[0] = x[1] * y[2] - x[2] * y[1];
    o[1] = x[2] * y[0] - x[0] * y[2];
    o[2] = x[0] * y[1] - x[1] * y[0];
  }
  return out;
}
}  // namespace

Var cross(const Var& a0, const Var& b0) {
  OpTimer t("cross");
  if (a0.dim() < 1 || b0.dim() < 1 || a0.size(-1) != 3 || b0.size(-1) != 3)
    throw std::invalid_argument("cross: last dim must be 3, got " + shape_str(a0.shape()) + " and " + shape_str(b0.shape()));
  Shape s = kern::broadcast_shapes(a0.shape(), b0.shape(), "cross");
  Var a = a0.shape() == s ? a0 : broadcast_to(a0, s), b = b0.shape() == s ? b0 : broadcast_to(b0, s);
  Tensor av = a.value().contiguous(), bv = b.value().contiguous();
  return make_result("cross", cross_k(av, bv), {a, b}, [av, bv](Node& n, const Tensor& g0) {
    Tensor g = g0.contiguous();
    if (n.parent_needs(0)) n.acc(0, cross_k(bv, g));  // ∂(g·(a×b))/∂a = b × g
    if (n.parent_needs(1)) n.acc(1, cross_k(g, av));  // ∂/∂b = g × a
  });
}

Var axis_angle_to_matrix(const Var& v) {
  OpTimer t("axis_angle_to_matrix");
  if (v.dim() < 1 || v.size(-1) != 3)
    throw std::invalid_argument("axis_angle_to_matrix: expected [..., 3], got " + shape_str(v.shape()));
  Tensor x = v.value().contiguous();
  const int64_t n = x.numel() / 3;
  Shape os = x.shape();
  os.push_back(3);
  Tensor R = Tensor::empty(os);
  for (int64_t i = 0; i < n; ++i) {
    double in[3] = {x.data()[3 * i], x.data()[3 * i + 1], x.data()[3 * i + 2]}, out[9];
    rodrigues(in, out);
    for (int k = 0; k < 9; ++k) R.data()[9 * i + k] = float(out[k]);
  }
  return make_result("axis_angle_to_matrix", R, {v}, [x, n](Node& nd, const Tensor& g0) {
    Tensor g = g0.contiguous();
    Tensor gx = Tensor::empty(x.shape());
    for (int64_t i = 0; i < n; ++i) {
      Dual<3> in[3], out[9];
      for (int k = 0; k < 3; ++k) {
        in[k] = Dual<3>(x.data()[3 * i + k]);
        in[k].d[k] = 1;
      }
      rodrigues(in, out);
      for (int k = 0; k < 3; ++k) {
        double s = 0;
        for (int e = 0; e < 9; ++e) s += out[e].d[k] * g.data()[9 * i + e];
        gx.data()[3 * i + k] = float(s);
      }
    }
    nd.acc(0, gx);
  });
}

Var matrix_to_axis_angle(const Var& Rv) {
  OpTimer t("matrix_to_axis_angle");
  if (Rv.dim() < 2 || Rv.size(-1) != 3 || Rv.size(-2) != 3)
    throw std::invalid_argument("matrix_to_axis_angle: expected [..., 3, 3], got " + shape_str(Rv.shape()));
  Tensor x = Rv.value().contiguous();
  const int64_t n = x.numel() / 9;
  Shape os(x.shape().begin(), x.shape().end() - 1);
  Tensor V = Tensor::empty(os);
  for (int64_t i = 0; i < n; ++i) {
    double in[9], out[3];
    for (int k = 0; k < 9; ++k) in[k] = x.data()[9 * i + k];
    log_rotation(in, out);
    for (int k = 0; k < 3; ++k) V.data()[3 * i + k] = float(out[k]);
  }
  return make_result("matrix_to_axis_angle", V, {Rv}, [x, n](Node& nd, const Tensor& g0) {
    Tensor g = g0.contiguous();
    Tensor gx = Tensor::empty(x.shape());
    for (int64_t i = 0; i < n; ++i) {
      Dual<9> in[9], out[3];
      for (int k = 0; k < 9; ++k) {
        in[k] = Dual<9>(x.data()[9 * i + k]);
        in[k].d[k] = 1;
      }
      log_rotation(in, out);
      for (int k = 0; k < 9; ++k) {
        double s = 0;
        for (int e = 0; e < 3; ++e) s += out[e].d[k] * g.data()[3 * i + e];
        gx.data()[9 * i + k] = float(s);
      }
    }
    nd.acc(0, gx);
  });
}

Var transform_points(const Var& R, const Var& t, const Var& p) {
  if (R.dim() < 2 || R.size(-1) != 3 || R.size(-2) != 3 || t.dim() < 1 || t.size(-1) != 3 || p.dim() < 2 ||
      p.size(-1) != 3)
    throw std::invalid_argument("transform_points: expected R [..., 3, 3], t [..., 3], p [..., P, 3], got " +
                                shape_str(R.shape()) + ", " + shape_str(t.shape()) + ", " + shape_str(p.shape()));
  return matmul(p, transpose(R, -1, -2)) + unsqueeze(t, -2);
}

Var grid_sample(const Grid3& grid, const Var& points) {
  OpTimer t("grid_sample");
  const Tensor& G = grid.values;
  if (G.dim() != 3 || !G.is_contiguous() || G.size(0) < 2 || G.size(1) < 2 || G.size(2) < 2)
    throw std::invalid_argument("grid_sample: grid values must be a contiguous [nx, ny, nz] tensor with every n >= 2, got " +
                                shape_str(G.shape()));
  if (points.dim() < 1 || points.size(-1) != 3)
    throw std::invalid_argument("grid_sample: points must be [..., 3], got " + shape_str(points.shape()));
  if (!(grid.voxel > 0)) throw std::invalid_argument("grid_sample: voxel size must be positive");
  Tensor P = points.value().contiguous();
  const int64_t n = P.numel() / 3;
  Shape os(P.shape().begin(), P.shape().end() - 1);
  Tensor out = Tensor::empty(os);
  Tensor dout = Tensor::empty(P.shape());  // d value / d point, used by backward
  const int64_t nx = G.size(0), ny = G.size(1), nz = G.size(2);
  const int64_t dims[3] = {nx, ny, nz};
  const float* g = G.data();
  const float inv = 1.f / grid.voxel;
#pragma omp parallel for if (n >= 4096) num_threads(num_threads()) schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    int64_t i0[3];
    float f[3], inside[3];
    for (int a = 0; a < 3; ++a) {
      float u = (P.data()[3 * i + a] - grid.origin[size_t(a)]) * inv;
      const float hi = float(dims[a] - 1);
      inside[a] = (u > 0.f && u < hi) ? 1.f : 0.f;
      if (std::isnan(u)) inside[a] = 1.f;  // keep NaN flowing instead of clamping it away
      u = std::isnan(u) ? u : std::min(std::max(u, 0.f), hi);
      int64_t c = std::isnan(u) ? 0 : std::min<int64_t>(int64_t(std::floor(u)), dims[a] - 2);
      i0[a] = c;
      f[a] = u - float(c);
    }
    auto at = [&](int dx, int dy, int dz) { return g[((i0[0] + dx) * ny + (i0[1] + dy)) * nz + (i0[2] + dz)]; };
    float c000 = at(0, 0, 0), c001 = at(0, 0, 1), c010 = at(0, 1, 0), c011 = at(0, 1, 1);
    float c100 = at(1, 0, 0), c101 = at(1, 0, 1), c110 = at(1, 1, 0), c111 = at(1, 1, 1);
    float fx = f[0], fy = f[1], fz = f[2];
    float c00 = c000 * (1 - fz) + c001 * fz, c01 = c010 * (1 - fz) + c011 * fz;
    float c10 = c100 * (1 - fz) + c101 * fz, c11 = c110 * (1 - fz) + c111 * fz;
    float c0 = c00 * (1 - fy) + c01 * fy, c1 = c10 * (1 - fy) + c11 * fy;
    out.data()[i] = c0 * (1 - fx) + c1 * fx;
    float dx = c1 - c0;
    float dy = (c01 - c00) * (1 - fx) + (c11 - c10) * fx;
    float dz = ((c001 - c000) * (1 - fy) + (c011 - c010) * fy) * (1 - fx) +
               ((c101 - c100) * (1 - fy) + (c111 - c110) * fy) * fx;
    dout.data()[3 * i] = dx * inv * inside[0];
    dout.data()[3 * i + 1] = dy * inv * inside[1];
    dout.data()[3 * i + 2] = dz * inv * inside[2];
  }
  return make_field_result("grid_sample", out, points, dout);
}

}  // namespace funco::nn
