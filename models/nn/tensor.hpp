#pragma once
// Raw float32 tensor storage: shape, strides, offset into a shared buffer. No autograd here
// (see autograd.hpp): this layer is plain data + views, the graph layer sits on top.
//
// Views (reshape of contiguous data, permute, transpose, slice) share the buffer; ops that need
// dense input call contiguous(), which is free when the tensor already is contiguous.
// Buffers come from a size-keyed pool, so repeated inference with the same shapes allocates nothing.
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

namespace funco::nn {

using Shape = std::vector<int64_t>;
std::string shape_str(const Shape& s);  // "[2, 3]"
int64_t numel_of(const Shape& s);

// Deterministic random numbers (own Box–Muller, so streams are identical on every platform).
class Rng {
 public:
  explicit Rng(uint64_t seed = 0x5EED) : s_(seed ? seed : 1) {}
  uint64_t next_u64();
  float uniform(float lo = 0.f, float hi = 1.f);
  float normal();
  int64_t randint(int64_t n);  // [0, n)
  void seed(uint64_t s) { s_ = s ? s : 1; has_spare_ = false; }

 private:
  uint64_t s_;
  bool has_spare_ = false;
  float spare_ = 0;
};

// Buffer pool statistics (for tests that check inference does not allocate).
struct PoolStats {
  uint64_t fresh_allocations = 0;  // buffers obtained from the system
  uint64_t reused = 0;             // buffers served from the pool
};
PoolStats pool_stats();
void pool_clear();  // returns cached buffers to the system

class Tensor {
 public:
  Tensor() = default;
  explicit Tensor(Shape shape);  // zero-filled, contiguous
  static Tensor empty(Shape shape);  // uninitialised contents
  static Tensor zeros(Shape shape) { return Tensor(std::move(shape)); }
  static Tensor ones(Shape shape) { return full(std::move(shape), 1.f); }
  static Tensor full(Shape shape, float v);
  static Tensor scalar(float v) { return full({}, v); }
  static Tensor from(Shape shape, const std::vector<float>& values);  // throws on size mismatch
  static Tensor randn(Shape shape, Rng& rng, float stddev = 1.f);
  static Tensor uniform(Shape shape, Rng& rng, float lo, float hi);
  static Tensor arange(int64_t n);

  bool defined() const { return buf_ != nullptr; }
  const Shape& shape() const { return shape_; }
  const Shape& strides() const { return strides_; }
  int64_t dim() const { return int64_t(shape_.size()); }
  int64_t size(int64_t d) const;  // negative d counts from the end
  int64_t numel() const { return numel_; }
  bool is_contiguous() const;
  // Pointer to element 0 (honours the view offset). Only valid as a dense array when contiguous.
  float* data() { return buf_.get() + offset_; }
  const float* data() const { return buf_.get() + offset_; }
  bool shares_buffer(const Tensor& o) const { return buf_ == o.buf_; }
  long use_count() const { return buf_.use_count(); }

  Tensor contiguous() const;  // itself when already contiguous
  Tensor clone() const;       // always a fresh contiguous copy
  Tensor reshape(Shape shape) const;  // view when contiguous; one -1 allowed
  Tensor permute(const std::vector<int64_t>& perm) const;  // view
  Tensor transpose(int64_t d0, int64_t d1) const;           // view
  Tensor slice(int64_t dim, int64_t start, int64_t end) const;  // view, [start, end)
  Tensor unsqueeze(int64_t dim) const;
  Tensor squeeze(int64_t dim) const;

  float item() const;  // single-element tensors only
  float at(std::initializer_list<int64_t> idx) const;
  std::vector<float> to_vector() const;
  void fill_(float v);
  void copy_from(const Tensor& src);  // same shape, any strides

 private:
  std::shared_ptr<float> buf_;
  Shape shape_, strides_;
  int64_t offset_ = 0, numel_ = 0;
};

// Normalises a possibly negative dimension index; throws naming `op` when out of range.
int64_t norm_dim(int64_t d, int64_t ndim, const char* op);

// Integer index tensor for gather/scatter/embedding/sampling ops (no gradient flows through indices).
struct Index {
  Shape shape;
  std::vector<int64_t> data;
  Index() = default;
  Index(Shape s, std::vector<int64_t> d);
  int64_t numel() const { return int64_t(data.size()); }
};

}  // namespace funco::nn
