#pragma once
// The report's interactive 3D page: viewer.html (eval/viewer/viewer.html) with three.js r147 copied beside it
// (eval/viewer/three-0.147.0, MIT licence included) and the sample grasps as binary glTF embedded in
// viewer/grasps.js, so it opens offline from file:// (browsers refuse fetch and ES modules there).
#include <filesystem>
#include <string>
#include <vector>

#include "models/hand/grasp_gltf.hpp"

namespace funco::eval {

struct ViewerGrasp {
  std::string title;  // the picker's entry
  std::string info;   // the line under the controls: verdict, displacement, penetration
  std::string glb;    // the grasp's .glb bytes (models/hand/grasp_gltf.hpp)
};

// Writes out/viewer.html and out/viewer/*; returns the files written. InputError when `grasps` is empty.
std::vector<std::filesystem::path> write_viewer(const std::filesystem::path& out, const std::vector<ViewerGrasp>& grasps);

// The scenes of a grasp in 3D: the grasp itself, then (with_states) the simulator's outer (start) and inner
// (closing set-point) joint states at the same wrist pose (closing_targets, default SimOptions).
std::vector<GraspScene> grasp_scenes(const HandModel& m, const FunctionalHand& fh, const Eigen::VectorXd& q,
                                     bool with_states);

// Standard base64 (RFC 4648, with padding).
std::string base64(const std::string& bytes);

}  // namespace funco::eval
