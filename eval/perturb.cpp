#include "eval/perturb.hpp"

#include <random>

namespace funco::eval {

std::vector<grasps::GraspRecord> perturb_wrists(std::vector<grasps::GraspRecord> records, double metres, uint64_t seed,
                                                size_t first_index) {
  if (metres == 0) return records;
  for (size_t k = 0; k < records.size(); ++k) {
    const size_t i = first_index + k;
    std::seed_seq seq{uint32_t(seed), uint32_t(seed >> 32), uint32_t(i), uint32_t(uint64_t(i) >> 32)};
    std::mt19937_64 rng(seq);
    std::normal_distribution<double> normal;
    Eigen::Vector3d d;
    do d = {normal(rng), normal(rng), normal(rng)};
    while (d.norm() < 1e-9);  // an isotropic Gaussian, normalised: uniform on the sphere
    records[k].T_w.translation() += metres * d.normalized();
  }
  return records;
}

}  // namespace funco::eval
