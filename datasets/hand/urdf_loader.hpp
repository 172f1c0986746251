#pragma once
// URDF (urdfdom) + meshes (assimp) -> HandModel. Handles D(R,O) URDFs with virtual wrist joints and plain
// maker URDFs (package:// mesh paths, mimic joints, primitive geometry).
#include <filesystem>
#include <string>

#include "models/hand/hand_model.hpp"

namespace funco {

HandModel load_hand_urdf(const std::filesystem::path& urdf_path, const std::string& name = "");
// `where` names the source in error messages; relative mesh paths resolve against base_dir.
HandModel load_hand_urdf_string(const std::string& xml, const std::filesystem::path& base_dir,
                                const std::string& name, const std::string& where);

// Triangle mesh of a mesh file (STL/OBJ/DAE/...), scaled; InputError naming the file on failure.
TriMesh load_mesh_file(const std::filesystem::path& path, const Eigen::Vector3d& scale = Eigen::Vector3d::Ones());

TriMesh box_mesh(const Eigen::Vector3d& size);
TriMesh cylinder_mesh(double radius, double length, int segments = 24);  // axis z, centred
TriMesh sphere_mesh(double radius, int subdivisions = 2);

}  // namespace funco
