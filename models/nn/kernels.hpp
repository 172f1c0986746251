#pragma once
// Dense float32 kernels used by the ops (no graph): GEMM on Eigen, broadcasting, reductions,
// plus the engine-wide FLOP counter, thread setting and the optional per-op profiler.
#include <chrono>
#include <cstdint>
#include <map>
#include <string>

#include "models/nn/tensor.hpp"

namespace funco::nn {

// ---- threads: the engine partitions work into a shape-determined number of pieces, so results
// never depend on how many threads ran them or in which order.
void set_num_threads(int n);  // 0 = all cores
int num_threads();

// ---- FLOP counter of matmul-class ops (2·m·n·k per GEMM), forward and backward.
uint64_t flop_count();
void reset_flop_count();
void add_flops(uint64_t f);

// ---- per-op wall-clock profiler (off by default; one relaxed load when off).
struct OpProfile {
  double seconds = 0;
  uint64_t calls = 0;
};
void set_profiling(bool on);
bool profiling();
std::map<std::string, OpProfile> profile_snapshot();
void profile_reset();
void profile_add(const char* name, double seconds, bool backward);
// Times one op (forward) or one node's backward closure; keys are "name" and "name.bwd".
class OpTimer {
 public:
  explicit OpTimer(const char* name, bool backward = false) : name_(profiling() ? name : nullptr), bwd_(backward) {
    if (name_) t0_ = std::chrono::steady_clock::now();
  }
  ~OpTimer() {
    if (name_) profile_add(name_, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count(), bwd_);
  }
  OpTimer(const OpTimer&) = delete;
  OpTimer& operator=(const OpTimer&) = delete;

 private:
  const char* name_;
  bool bwd_;
  std::chrono::steady_clock::time_point t0_;
};

namespace kern {

// C[M,N] = alpha * op(A) * op(B) + beta * C, row-major with leading dimensions.
// op(A) is A (M×K, lda) or, when ta, Aᵀ where A is stored K×M. Counts its FLOPs.
void gemm(bool ta, bool tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
          const float* B, int64_t ldb, float beta, float* C, int64_t ldc);
// Same contract, always on the calling thread (for callers that parallelise over a batch).
void gemm_st(bool ta, bool tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
             const float* B, int64_t ldb, float beta, float* C, int64_t ldc);

// Shape that a and b broadcast to (numpy rules); throws naming op and both shapes.
Shape broadcast_shapes(const Shape& a, const Shape& b, const char* op);
// Strides of t viewed as `out` shape with broadcast dims stride 0.
Shape broadcast_strides(const Tensor& t, const Shape& out);

enum class BinOp { Add, Sub, Mul, Div };
Tensor binary(BinOp op, const Tensor& a, const Tensor& b, const char* name);
// Sums g (of a broadcast shape) down to `shape`.
Tensor sum_to(const Tensor& g, const Shape& shape);
// Expands t to `shape` (materialised).
Tensor expand(const Tensor& t, const Shape& shape);

// In-place a += b (same shape, a contiguous).
void add_inplace(Tensor& a, const Tensor& b);
Tensor scale(const Tensor& a, float s);

// Views a contiguous tensor as [outer, n, inner] around dim d.
struct Split3 {
  int64_t outer, n, inner;
};
Split3 split3(const Shape& s, int64_t d);
// Sum over one dim (double accumulation), keepdim shape result.
Tensor sum_dim(const Tensor& x, int64_t d);

}  // namespace kern
}  // namespace funco::nn
