#pragma once
// Functional hand: the annotation applied to a HandModel. Everything here is derived, never hand-written:
// interaction regions + weights, canonical part frames, node attributes, the part graph and its hop
// distances, and the closing rule of every joint (used by the simulator and the synthesiser).
#include <array>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "models/hand/part_schema.hpp"
#include "models/hand/hand_model.hpp"

namespace funco {

struct FunctionalOptions {
  bool fpa = true;   // functional part alignment; false: one node per physical link, generic labels
  bool cfa = true;   // canonical frame alignment; false: native URDF link axes
  int cloud_points = 128;
  uint64_t seed = 7;
};

constexpr int kNodeAttr = 27;  // type(6) digit(6) extents(3) 2 x joint(axis 3, lower, upper, present)

struct FunctionalPart {
  int slot = -1;  // schema slot (no-fpa: node index)
  std::string name;
  PartType type = PartType::Wrist;
  Digit digit = Digit::Wrist;
  std::vector<int> links;
  int frame_link = 0;
  Pose local;                          // part frame in frame_link coordinates: R = [f c l], t = region centroid
  Eigen::Vector3d closing_link;        // annotated closing axis in frame_link coordinates (even with no-cfa)
  std::vector<Eigen::Vector3d> cloud;  // part surface points in the part frame
  std::vector<Eigen::Vector3d> normals;
  std::vector<float> region_weight;    // per cloud point; 0 outside the interaction region; sums to 1
  std::vector<int> dofs;               // joints between the parent part and this part
  int parent = -1;                     // parent part in the hand graph
  Eigen::Vector3d extents = Eigen::Vector3d::Zero();
};

struct JointRole {
  bool abduction = true;  // abduction joints (and joints moving no part) stay put when the hand closes
  int closing_sign = 0;   // +1: increasing the joint closes the hand; -1: decreasing does
  int part = -1;          // the part whose motion decided it
  // The joint keeps its value while the hand closes (simulator closing rule, synthesiser, seeds).
  bool holds() const { return abduction || closing_sign == 0; }
};

struct FunctionalHand {
  std::string hand;
  bool right_handed = true;
  FunctionalOptions options;
  std::vector<FunctionalPart> parts;  // parts[0] is the wrist
  std::array<int, kSlots> slot_part{};  // slot -> part index, -1 if absent
  std::vector<std::pair<int, int>> edges;  // (parent, child) part indices
  Eigen::MatrixXi hops;                  // all-pairs shortest-path hop counts between parts, -1 if unreachable
  std::vector<JointRole> roles;          // per dof
  Eigen::VectorXd q_canon;               // configuration the regions were derived in

  int valid_parts() const { return int(parts.size()); }
  // kSlots x kNodeAttr, zero rows for absent slots, in the left-hand convention.
  Eigen::MatrixXf node_attributes(const HandModel& m) const;
};

// Validates the annotation against the model (errors name file, part, field) and derives everything.
FunctionalHand build_functional(const HandModel& m, const Annotation& a, const FunctionalOptions& opt = {});

// World pose of every part for the FK state in ws.
void part_poses(const FunctionalHand& fh, const FkWorkspace& ws, std::vector<Pose>& out);
// Poses relative to the wrist part, mirrored into the left-hand convention for right hands.
void wrist_relative(const FunctionalHand& fh, const std::vector<Pose>& world, std::vector<Pose>& out);
// Reflection across the wrist's forward-closing plane (flips the lateral axis); an involution.
Pose mirror_lateral(const Pose& rel);

// q_ref = lower * p + upper * (1 - p), p ~ U(0.65, 0.85) per joint (the D(R,O) family's choice).
Eigen::VectorXd sample_reference_config(const HandModel& m, std::mt19937_64& rng);

// Finger-length scaling: every finger link, its geometry and downstream joint offsets stretched by s along
// its part's forward axis; palm, topology, axes, limits and frame orientations kept.
HandModel scale_fingers(const HandModel& m, const FunctionalHand& fh, double s);

// Largest |RᵀR - I| over the part frames at the given FK state.
double max_frame_orthonormality_error(const FunctionalHand& fh, const FkWorkspace& ws);

}  // namespace funco
