#pragma once
// A grasp as a binary glTF (models/render/gltf.hpp), to turn around in a 3D tool: the hand's links at (T_w, q),
// coloured by digit as in the annotation renders, the object, in red the hand's surface points more than 0.5 mm
// inside the object (covering points at 1 mm, as the validity rule's depth measure reads them) and in green those in
// contact (0.5 mm inside to 1.5 mm outside). Further joint vectors of the
// same wrist pose (the simulator's outer and inner states) become further scenes.
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "models/hand/functional.hpp"
#include "models/mesh/mesh.hpp"

namespace funco {

struct GraspScene {
  std::string name;   // e.g. "grasp", "outer (simulation start)"
  Eigen::VectorXd q;
};

// scenes: the first is the grasp as given; extras_json: JSON text stored in every scene (verdict, depth, ...).
std::string grasp_glb(const HandModel& m, const FunctionalHand& fh, const Pose& T_w, const std::vector<GraspScene>& scenes,
                      const TriMesh& object, const std::function<double(const Eigen::Vector3d&)>& object_sdf,
                      const std::string& extras_json = "{}");

}  // namespace funco
