#pragma once
// Robustness probes: the same grasps with the wrist moved a fixed distance in a random direction. Simulating them
// measures how marginal a grasp set is (docs/log.md, session 10: the training grasps hold at 91 % as they are and at
// 68 % moved 2 mm).
#include <cstdint>
#include <vector>

#include "datasets/grasps/record.hpp"

namespace funco::eval {

// Record i moves by `metres` along a direction uniform on the sphere, drawn from (seed, i) alone: the same file and
// seed give the same probes. Rotation and joints are unchanged; metres = 0 returns the records as they are.
// first_index: records[k] is record first_index + k of a larger list (an mpirun rank's share), drawn as such.
std::vector<grasps::GraspRecord> perturb_wrists(std::vector<grasps::GraspRecord> records, double metres, uint64_t seed = 1,
                                                size_t first_index = 0);

}  // namespace funco::eval
