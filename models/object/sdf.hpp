#pragma once
// Signed distance field of an object on a regular grid (negative inside), built from exact CGAL queries
// (see exact.hpp), queried by trilinear interpolation. Plain C++, no CGAL: hot loops in the synthesiser,
// losses and simulator call this.
//
// Two gradients:
//  * grad (exact derivative of the trilinear interpolant): consistent with the value, what an optimiser
//    differentiating sdf(p) needs; discontinuous across cell faces.
//  * smooth_grad: trilinear interpolation of per-node central-difference gradients precomputed on the
//    grid. Continuous across cells (C0), as implicit integrators need (docs/design.md §9); it is NOT the derivative
//    of the value, it differs from it by O(voxel).
// Outside the grid the value is extrapolated as sdf(clamped point) + distance to the box (an upper bound
// of the distance growth), gradient = in-box gradient components plus the outward box direction.
#include <array>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "pipeline/core/io.hpp"

namespace funco {
struct TriMesh;
}

namespace funco::object {

class ExactSdf;

inline constexpr int kDefaultSdfResolution = 96;

struct SdfOptions {
  int resolution = kDefaultSdfResolution;  // cells along the longest axis of the padded box
  double padding = 0.10;                   // padding on every side, as a fraction of the longest extent
  int jobs = 1;                            // threads for the build (the objects stage parallelises over objects)
};

class SdfGrid {
 public:
  SdfGrid() = default;
  SdfGrid(Eigen::Vector3d origin, double voxel, std::array<int, 3> dims, std::vector<float> values);

  // Raw grid: node (i,j,k) sits at origin + voxel*(i,j,k); values[i + nx*(j + ny*k)].
  const Eigen::Vector3d& origin() const { return origin_; }
  double voxel() const { return voxel_; }
  const std::array<int, 3>& dims() const { return dims_; }
  const std::vector<float>& values() const { return values_; }
  const std::vector<float>& node_gradients() const { return node_grad_; }  // 3 per node, central differences
  Eigen::Vector3d upper() const { return origin_ + voxel_ * Eigen::Vector3d(dims_[0] - 1, dims_[1] - 1, dims_[2] - 1); }
  bool empty() const { return values_.empty(); }

  double sdf(const Eigen::Vector3d& p) const;
  double sdf_and_grad(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const;         // exact interpolant gradient
  double sdf_and_smooth_grad(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const;  // C0 gradient field

  // Batched over n points (row-major n x 3). grad: n x 3. No allocation.
  void sdf(const double* points, size_t n, double* values) const;
  void sdf_and_grad(const double* points, size_t n, double* values, double* grads) const;
  void sdf_and_smooth_grad(const double* points, size_t n, double* values, double* grads) const;

  void serialize(BinWriter& w) const;
  static SdfGrid deserialize(BinReader& r);  // CorruptCache on inconsistent data

 private:
  template <int Mode> double eval(const Eigen::Vector3d& p, Eigen::Vector3d* grad) const;
  void compute_node_gradients();
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double voxel_ = 0;
  std::array<int, 3> dims_{0, 0, 0};
  std::vector<float> values_;
  std::vector<float> node_grad_;
};

// Grid box and dims for a mesh bounding box and options (shared by build and tests).
void sdf_grid_layout(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const SdfOptions& opt, Eigen::Vector3d& origin,
                     double& voxel, std::array<int, 3>& dims);

struct SdfBuildStats {
  size_t nodes = 0;
  size_t inside_tests = 0;  // exact inside tests needed after the flood fill
  double seconds = 0;
};

// Exact unsigned distance at every node; signs by a flood fill over grid edges that provably cross no
// surface (d(a) + d(b) > edge length), with one exact inside test per connected region (the region
// touching the box border is outside). Exact signs at nodes, so trilinear error <= half a voxel diagonal.
SdfGrid build_sdf(const TriMesh& mesh, const ExactSdf& exact, const SdfOptions& opt = {}, SdfBuildStats* stats = nullptr);

}  // namespace funco::object
