#pragma once
// Packed parameter weights for inference. While a PackedWeights::Use scope is open on a thread, the linear op
// multiplies each parameter weight through a copy packed once (panels of 32 output columns × K) with a
// broadcast kernel that streams the panels. At the generator's shapes (25 rows per grasp; the `paper` config's
// 50 MB of weights streamed from L3/DRAM at every DDIM step) that runs at about twice the rate of Eigen's GEMM,
// which repacks its right-hand side on every call (docs/model.md). Entries are keyed by the parameter's node
// (held, so its address cannot be reused) and its version, which Var::mutable_value() bumps: an optimiser
// step or a checkpoint load makes the next use repack.
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "models/nn/autograd.hpp"

namespace funco::nn {

namespace kern {
struct PackedWeight {
  int64_t N = 0, K = 0;       // the weight is [N, K] (out, in)
  std::vector<float> panels;  // ceil(N / 32) panels of K rows × 32 columns, zero-padded
};
void pack_weight(const float* W, int64_t N, int64_t K, PackedWeight& out);
// C[M, N] += A[M, K] · Wᵀ for W packed by pack_weight. Counts its FLOPs; splits the panels over the engine's
// threads only when the product is large (each output element is always computed by one thread, in one order).
// Needs AVX-512 (packing_supported()).
void gemm_packed(int64_t M, const float* A, int64_t lda, const PackedWeight& W, float* C, int64_t ldc);
bool packing_supported();
}  // namespace kern

class PackedWeights {
 public:
  // Routes this thread's linear ops through `cache` until the scope closes (scopes nest).
  class Use {
   public:
    explicit Use(PackedWeights& cache);
    ~Use();
    Use(const Use&) = delete;
    Use& operator=(const Use&) = delete;

   private:
    PackedWeights* previous_;
  };

  // The packed copy of parameter W [N, K] from the cache in use on this thread (packed or repacked as
  // needed); nullptr when none is in use, W is not a contiguous 2-d parameter, or packing is unsupported.
  static const kern::PackedWeight* lookup(const Var& W);

 private:
  struct Entry {
    NodePtr node;  // held
    uint64_t version = 0;
    kern::PackedWeight packed;
  };
  std::unordered_map<const Node*, Entry> entries_;
};

}  // namespace funco::nn
