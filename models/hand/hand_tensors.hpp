#pragma once
// Functional-part tensors of one hand in the fixed 25-slot layout the model consumes; the `hands` stage
// caches them. Everything is in the left-hand convention (right hands mirrored).
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "models/hand/functional.hpp"

namespace funco {

struct HandTensors {
  std::string hand;
  int dof = 0;
  bool right_handed = true, fpa = true, cfa = true;
  int cloud_points = 0;                  // P
  int references = 0;                    // K sampled reference configurations
  std::vector<uint8_t> valid;            // 25
  Eigen::MatrixXf node_attr;             // 25 x kNodeAttr
  std::vector<float> clouds;             // 25 x P x 3, part frame
  std::vector<float> region;             // 25 x P interaction weights
  std::vector<int> edges;                // pairs of slots (parent, child)
  Eigen::MatrixXi hops;                  // 25 x 25, -1 where unreachable or absent
  std::vector<float> q_ref;              // K x D
  std::vector<float> ref_poses;          // K x 25 x 6: wrist-relative translation + axis-angle
  std::vector<int> closing_sign;         // D: +1 / -1 closes, 0 stays put (abduction, twist)
  std::vector<float> lower, upper;       // D
  double max_ortho_error = 0;            // over the part frames at the reference configurations

  std::vector<std::string> slot_names() const;
  int valid_count() const;
};

HandTensors make_hand_tensors(const HandModel& m, const FunctionalHand& fh, int references = 16, uint64_t seed = 1);
void save_hand_tensors(const std::filesystem::path& path, const HandTensors& t);
HandTensors load_hand_tensors(const std::filesystem::path& path);  // CorruptCache on damage

// Rotation matrix -> axis-angle vector (angle in [0, pi]).
Eigen::Vector3d rotation_to_axis_angle(const Eigen::Matrix3d& R);

}  // namespace funco
