#include "models/nn/tensor.hpp"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

namespace funco::nn {

std::string shape_str(const Shape& s) {
  std::string r = "[";
  for (size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + "]";
}

int64_t numel_of(const Shape& s) {
  int64_t n = 1;
  for (auto d : s) {
    if (d < 0) throw std::invalid_argument("tensor: negative dimension in shape " + shape_str(s));
    n *= d;
  }
  return n;
}

int64_t norm_dim(int64_t d, int64_t ndim, const char* op) {
  int64_t r = d < 0 ? d + ndim : d;
  if (r < 0 || r >= ndim)
    throw std::invalid_argument(std::string(op) + ": dim " + std::to_string(d) + " out of range for " +
                                std::to_string(ndim) + "-d tensor");
  return r;
}

// ---- Rng: xorshift64* + Box–Muller ----
uint64_t Rng::next_u64() {
  s_ ^= s_ >> 12;
  s_ ^= s_ << 25;
  s_ ^= s_ >> 27;
  return s_ * 0x2545F4914F6CDD1Dull;
}
float Rng::uniform(float lo, float hi) {
  double u = double(next_u64() >> 11) * (1.0 / 9007199254740992.0);
  return float(lo + (hi - lo) * u);
}
float Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = (double(next_u64() >> 11) + 1.0) * (1.0 / 9007199254740993.0);
  double u2 = double(next_u64() >> 11) * (1.0 / 9007199254740992.0);
  double r = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * M_PI * u2;
  spare_ = float(r * std::sin(a));
  has_spare_ = true;
  return float(r * std::cos(a));
}
int64_t Rng::randint(int64_t n) { return int64_t(next_u64() % uint64_t(n)); }

// ---- buffer pool: exact-size free lists, bounded total size ----
namespace {
struct Pool {
  std::mutex mu;
  std::unordered_map<size_t, std::vector<float*>> free;
  size_t cached_bytes = 0;
  PoolStats stats;
  static constexpr size_t kMaxCached = size_t(1) << 30;
  ~Pool() { clear(); }
  void clear() {
    std::lock_guard l(mu);
    for (auto& [n, v] : free)
      for (float* p : v) std::free(p);
    free.clear();
    cached_bytes = 0;
  }
};
Pool& pool() {
  static Pool* p = new Pool;  // leaked on purpose: tensors in static objects may outlive it otherwise
  return *p;
}

std::shared_ptr<float> alloc_buffer(int64_t n) {
  size_t count = size_t(std::max<int64_t>(n, 1));
  Pool& P = pool();
  float* p = nullptr;
  {
    std::lock_guard l(P.mu);
    auto it = P.free.find(count);
    if (it != P.free.end() && !it->second.empty()) {
      p = it->second.back();
      it->second.pop_back();
      P.cached_bytes -= count * sizeof(float);
      ++P.stats.reused;
    } else {
      ++P.stats.fresh_allocations;
    }
  }
  if (!p) {
    size_t bytes = (count * sizeof(float) + 63) / 64 * 64;
    p = static_cast<float*>(std::aligned_alloc(64, bytes));
    if (!p) throw std::bad_alloc();
  }
  return std::shared_ptr<float>(p, [count](float* q) {
    Pool& P = pool();
    std::lock_guard l(P.mu);
    if (P.cached_bytes + count * sizeof(float) > Pool::kMaxCached) {
      std::free(q);
      return;
    }
    P.free[count].push_back(q);
    P.cached_bytes += count * sizeof(float);
  });
}

Shape contiguous_strides(const Shape& s) {
  Shape st(s.size());
  int64_t acc = 1;
  for (int64_t i = int64_t(s.size()) - 1; i >= 0; --i) {
    st[i] = acc;
    acc *= s[i];
  }
  return st;
}

// Copies a strided view into a dense buffer, innermost dimension as the tight loop.
void strided_copy(const float* src, const Shape& shape, const Shape& strides, float* dst) {
  int64_t nd = int64_t(shape.size());
  if (nd == 0) {
    *dst = *src;
    return;
  }
  int64_t inner = shape[nd - 1], is = strides[nd - 1];
  int64_t outer = 1;
  for (int64_t i = 0; i < nd - 1; ++i) outer *= shape[i];
  std::vector<int64_t> idx(nd, 0);
  for (int64_t o = 0; o < outer; ++o) {
    int64_t off = 0;
    for (int64_t i = 0; i < nd - 1; ++i) off += idx[i] * strides[i];
    const float* s = src + off;
    if (is == 1)
      std::memcpy(dst, s, size_t(inner) * sizeof(float));
    else
      for (int64_t j = 0; j < inner; ++j) dst[j] = s[j * is];
    dst += inner;
    for (int64_t i = nd - 2; i >= 0; --i) {
      if (++idx[i] < shape[i]) break;
      idx[i] = 0;
    }
  }
}
}  // namespace

PoolStats pool_stats() {
  std::lock_guard l(pool().mu);
  return pool().stats;
}
void pool_clear() { pool().clear(); }

// ---- Tensor ----
Tensor Tensor::empty(Shape shape) {
  Tensor t;
  t.numel_ = numel_of(shape);
  t.strides_ = contiguous_strides(shape);
  t.shape_ = std::move(shape);
  t.buf_ = alloc_buffer(t.numel_);
  return t;
}
Tensor::Tensor(Shape shape) : Tensor(empty(std::move(shape))) { fill_(0.f); }
Tensor Tensor::full(Shape shape, float v) {
  Tensor t = empty(std::move(shape));
  t.fill_(v);
  return t;
}
Tensor Tensor::from(Shape shape, const std::vector<float>& values) {
  Tensor t = empty(std::move(shape));
  if (int64_t(values.size()) != t.numel_)
    throw std::invalid_argument("Tensor::from: " + std::to_string(values.size()) + " values for shape " +
                                shape_str(t.shape_));
  std::memcpy(t.data(), values.data(), values.size() * sizeof(float));
  return t;
}
Tensor Tensor::randn(Shape shape, Rng& rng, float stddev) {
  Tensor t = empty(std::move(shape));
  float* p = t.data();
  for (int64_t i = 0; i < t.numel_; ++i) p[i] = rng.normal() * stddev;
  return t;
}
Tensor Tensor::uniform(Shape shape, Rng& rng, float lo, float hi) {
  Tensor t = empty(std::move(shape));
  float* p = t.data();
  for (int64_t i = 0; i < t.numel_; ++i) p[i] = rng.uniform(lo, hi);
  return t;
}
Tensor Tensor::arange(int64_t n) {
  Tensor t = empty({n});
  for (int64_t i = 0; i < n; ++i) t.data()[i] = float(i);
  return t;
}

int64_t Tensor::size(int64_t d) const { return shape_[norm_dim(d, dim(), "size")]; }

bool Tensor::is_contiguous() const {
  int64_t acc = 1;
  for (int64_t i = dim() - 1; i >= 0; --i) {
    if (shape_[i] != 1 && strides_[i] != acc) return false;
    acc *= shape_[i];
  }
  return true;
}

Tensor Tensor::contiguous() const {
  if (is_contiguous()) return *this;
  Tensor t = empty(shape_);
  strided_copy(data(), shape_, strides_, t.data());
  return t;
}

Tensor Tensor::clone() const {
  Tensor t = empty(shape_);
  if (is_contiguous())
    std::memcpy(t.data(), data(), size_t(numel_) * sizeof(float));
  else
    strided_copy(data(), shape_, strides_, t.data());
  return t;
}

Tensor Tensor::reshape(Shape shape) const {
  int64_t known = 1, neg = -1;
  for (size_t i = 0; i < shape.size(); ++i) {
    if (shape[i] == -1) {
      if (neg >= 0) throw std::invalid_argument("reshape: more than one -1 in " + shape_str(shape));
      neg = int64_t(i);
    } else {
      known *= shape[i];
    }
  }
  if (neg >= 0 && known > 0 && numel_ % known == 0) shape[neg] = numel_ / known;
  if (numel_of(shape) != numel_)
    throw std::invalid_argument("reshape: cannot view " + shape_str(shape_) + " as " + shape_str(shape));
  Tensor t = is_contiguous() ? *this : contiguous();
  t.strides_ = contiguous_strides(shape);
  t.shape_ = std::move(shape);
  return t;
}

Tensor Tensor::permute(const std::vector<int64_t>& perm) const {
  if (int64_t(perm.size()) != dim())
    throw std::invalid_argument("permute: " + std::to_string(perm.size()) + " axes for " + shape_str(shape_));
  Tensor t = *this;
  std::vector<bool> seen(perm.size(), false);
  for (size_t i = 0; i < perm.size(); ++i) {
    int64_t p = norm_dim(perm[i], dim(), "permute");
    if (seen[p]) throw std::invalid_argument("permute: repeated axis");
    seen[p] = true;
    t.shape_[i] = shape_[p];
    t.strides_[i] = strides_[p];
  }
  return t;
}

Tensor Tensor::transpose(int64_t d0, int64_t d1) const {
  std::vector<int64_t> perm(dim());
  std::iota(perm.begin(), perm.end(), 0);
  std::swap(perm[norm_dim(d0, dim(), "transpose")], perm[norm_dim(d1, dim(), "transpose")]);
  return permute(perm);
}

Tensor Tensor::slice(int64_t d, int64_t start, int64_t end) const {
  d = norm_dim(d, dim(), "slice");
  if (start < 0) start += shape_[d];
  if (end < 0) end += shape_[d];
  if (start < 0 || end > shape_[d] || start > end)
    throw std::invalid_argument("slice: range [" + std::to_string(start) + ", " + std::to_string(end) +
                                ") out of bounds for dim " + std::to_string(d) + " of " + shape_str(shape_));
  Tensor t = *this;
  t.offset_ += start * strides_[d];
  t.shape_[d] = end - start;
  t.numel_ = numel_of(t.shape_);
  return t;
}

Tensor Tensor::unsqueeze(int64_t d) const {
  d = norm_dim(d, dim() + 1, "unsqueeze");
  Tensor t = *this;
  int64_t st = d < dim() ? shape_[d] * strides_[d] : 1;
  t.shape_.insert(t.shape_.begin() + d, 1);
  t.strides_.insert(t.strides_.begin() + d, st);
  return t;
}

Tensor Tensor::squeeze(int64_t d) const {
  d = norm_dim(d, dim(), "squeeze");
  if (shape_[d] != 1) throw std::invalid_argument("squeeze: dim " + std::to_string(d) + " of " + shape_str(shape_) + " is not 1");
  Tensor t = *this;
  t.shape_.erase(t.shape_.begin() + d);
  t.strides_.erase(t.strides_.begin() + d);
  return t;
}

float Tensor::item() const {
  if (numel_ != 1) throw std::invalid_argument("item: tensor of shape " + shape_str(shape_) + " is not a scalar");
  return *data();
}

float Tensor::at(std::initializer_list<int64_t> idx) const {
  if (int64_t(idx.size()) != dim()) throw std::invalid_argument("at: wrong number of indices for " + shape_str(shape_));
  int64_t off = 0, i = 0;
  for (int64_t v : idx) {
    if (v < 0 || v >= shape_[i]) throw std::out_of_range("at: index out of range for " + shape_str(shape_));
    off += v * strides_[i++];
  }
  return data()[off];
}

std::vector<float> Tensor::to_vector() const {
  Tensor c = contiguous();
  return std::vector<float>(c.data(), c.data() + numel_);
}

void Tensor::fill_(float v) {
  if (!is_contiguous()) throw std::invalid_argument("fill_: tensor is a non-contiguous view");
  float* p = data();
  for (int64_t i = 0; i < numel_; ++i) p[i] = v;
}

void Tensor::copy_from(const Tensor& src) {
  if (src.shape_ != shape_)
    throw std::invalid_argument("copy_from: shape " + shape_str(src.shape_) + " into " + shape_str(shape_));
  if (!is_contiguous()) throw std::invalid_argument("copy_from: destination is a non-contiguous view");
  if (src.is_contiguous())
    std::memmove(data(), src.data(), size_t(numel_) * sizeof(float));
  else
    strided_copy(src.data(), src.shape_, src.strides_, data());
}

Index::Index(Shape s, std::vector<int64_t> d) : shape(std::move(s)), data(std::move(d)) {
  if (numel_of(shape) != int64_t(data.size()))
    throw std::invalid_argument("Index: " + std::to_string(data.size()) + " values for shape " + shape_str(shape));
}

}  // namespace funco::nn
