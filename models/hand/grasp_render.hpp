#pragma once
// Picture of a grasp: the hand at (T_w, q) around an object mesh, seen from two sides.
#include <array>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "models/hand/hand_model.hpp"

namespace funco {

// object_sdf (optional): hand triangles with a corner more than 0.5 mm inside the object are drawn red, so a hand
// sunk into the object shows where.
cv::Mat render_grasp(const HandModel& m, const Pose& T_w, const Eigen::VectorXd& q,
                     const std::vector<Eigen::Vector3d>& object_vertices,
                     const std::vector<std::array<int, 3>>& object_triangles, const std::string& title, int view_size = 320,
                     const std::function<double(const Eigen::Vector3d&)>& object_sdf = {});

}  // namespace funco
