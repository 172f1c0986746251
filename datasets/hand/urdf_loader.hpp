#pragma once
// URDF (urdfdom) + meshes (assimp) -> HandModel. Handles D(R,O) URDFs with virtual wrist joints and plain
// maker URDFs (package:// mesh paths, mimic joints, primitive geometry: models/mesh primitives).
#include <filesystem>
#include <string>

#include "models/hand/hand_model.hpp"

namespace funco {

HandModel load_hand_urdf(const std::filesystem::path& urdf_path, const std::string& name = "");
// `where` names the source in error messages; relative mesh paths resolve against base_dir.
HandModel load_hand_urdf_string(const std::string& xml, const std::filesystem::path& base_dir,
                                const std::string& name, const std::string& where);

}  // namespace funco
