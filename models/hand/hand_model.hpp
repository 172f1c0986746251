#pragma once
// Immutable kinematic + geometric model of a robot hand, and the mutable FK workspace.
//
// A grasp is always (T_w, q): T_w = pose of the hand's root link in the object frame, q = the D independent
// internal joints (mimic joints follow their leader). URDFs with D(R,O)'s six virtual wrist joints are loaded
// with that chain stripped; to_dro_q / from_dro_q convert to and from D(R,O)'s q-vector layout.
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "models/geometry/pose.hpp"
#include "models/mesh/mesh.hpp"

namespace funco {

enum class JointType { Fixed, Revolute, Prismatic };

struct Link {
  std::string name;
  int parent = -1;          // index of the parent link, -1 for the root
  std::string joint;        // name of the joint to the parent
  JointType type = JointType::Fixed;
  Pose origin;              // parent link frame -> joint frame at zero joint value
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // in the joint frame (unit)
  int dof = -1;             // index into q driving this joint, -1 if fixed
  double mult = 1, offset = 0;  // joint value = mult * q[dof] + offset (mimic joints; 1, 0 otherwise)
  bool mimic = false;
  TriMesh visual, collision;
  std::vector<int> movable_chain;  // this link and its ancestors whose joint moves, root side first
  // The geometry the link collides with: its collision mesh, the visual one if it has none.
  const TriMesh& geometry() const { return collision.empty() ? visual : collision; }
};

struct HandModel {
  std::string name;
  std::string source;              // URDF path (for messages)
  std::vector<Link> links;         // topological order, links[0] is the root
  std::vector<std::string> dof_names;
  Eigen::VectorXd lower, upper;    // joint limits of q
  bool has_virtual_wrist = false;  // URDF came with D(R,O)'s virtual joints
  Pose mount;                      // virtual_link_yaw -> root (the virtual_robot joint origin)
  std::vector<int> dro_links;      // links whose joint values form D(R,O)'s joint block (DFS order)
  std::vector<std::string> mesh_files;  // resolved mesh paths (cache dependencies)

  int dof() const { return int(dof_names.size()); }
  int link_index(const std::string& link_name) const;  // -1 if absent
  int dof_index(const std::string& joint_name) const;  // -1 if absent
  Eigen::VectorXd clamp(const Eigen::VectorXd& q) const;
  Eigen::VectorXd mid() const { return 0.5 * (lower + upper); }

  // D(R,O) layout: [x, y, z, roll, pitch, yaw, movable joints in URDF depth-first order, mimic included].
  Eigen::VectorXd to_dro_q(const Pose& T_w, const Eigen::VectorXd& q) const;
  void from_dro_q(const Eigen::VectorXd& dro, Pose& T_w, Eigen::VectorXd& q) const;
  int dro_dim() const { return 6 + int(dro_links.size()); }
};

// Link poses for one (T_w, q). Sized once per model; forward_kinematics never allocates.
struct FkWorkspace {
  std::vector<Pose> link;                  // world (object-frame) pose of every link
  std::vector<Eigen::Vector3d> axis_world;   // joint axis of every link in world coordinates
  std::vector<Eigen::Vector3d> origin_world; // joint origin of every link in world coordinates
  explicit FkWorkspace(const HandModel& m) : link(m.links.size()), axis_world(m.links.size()), origin_world(m.links.size()) {}
};

void forward_kinematics(const HandModel& m, const Pose& T_w, const Eigen::VectorXd& q, FkWorkspace& ws);
// Link poses (wrist frame) at each configuration, clamped to the limits: setup work, allocates.
std::vector<std::vector<Pose>> link_poses_at(const HandModel& m, const std::vector<Eigen::VectorXd>& configs);
// True when a and b lie on one kinematic chain (one is the other or its ancestor): their meshes meet at joints.
bool on_one_chain(const HandModel& m, int a, int b);

// Jacobian of a world point x rigidly attached to `link`, w.r.t. (wrist translation δt, wrist rotation δω
// as a world-frame rotation vector about the world origin, q): J is 3 x (6 + D), overwritten.
// Perturbation model: T_w <- (exp(δω), δt) * T_w.
void point_jacobian(const HandModel& m, const FkWorkspace& ws, int link, const Eigen::Vector3d& x,
                    Eigen::Ref<Eigen::MatrixXd> J);

struct SurfaceSample {
  int link;
  Eigen::Vector3d p, n;  // in the link frame
};
// Area-weighted samples over the chosen geometry of the given links (all links if empty).
// Deterministic for a seed; normals from triangle winding.
std::vector<SurfaceSample> sample_surface(const HandModel& m, int n, uint64_t seed, bool collision = false,
                                          const std::vector<int>& links = {});

// The contact samples of one link, shared by the simulator and the synthesiser so both see the same points:
// ceil(area / spacing²) samples clamped to [min_n, max_n], on the collision mesh (the visual one if there is none),
// seeded per link; empty for a link without geometry.
std::vector<SurfaceSample> link_contact_samples(const HandModel& m, int link, double spacing, int min_n, int max_n,
                                                uint64_t seed);

// Uniform double in [0,1) from a 64-bit engine, identical on every standard library.
inline double uniform01(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }

}  // namespace funco
