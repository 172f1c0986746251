#pragma once
// The canonical part schema (25 slots) and a hand's functional annotation as data: which links form each part,
// the part's forward/closing axes and its interaction region (docs/annotation.md). Read from YAML by
// datasets/hand/annotation.hpp; applied to a HandModel by models/hand/functional.hpp.
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace funco {

// The 25-slot canonical schema.
enum class PartType { Wrist, Metacarpal, Proximal, Middle, Distal, Tip };
enum class Digit { Wrist, Thumb, Index, Middle, Ring, Little };
constexpr int kSlots = 25;
constexpr int kPartTypes = 6, kDigits = 6;
struct SlotInfo {
  const char* name;
  PartType type;
  Digit digit;
};
const std::array<SlotInfo, kSlots>& slots();
int slot_index(const std::string& name);  // -1 if unknown
const char* digit_name(Digit d);
const char* part_type_name(PartType t);

struct RegionSpec {
  std::vector<std::string> links;  // surface to select from; empty = the part's links
  std::string facing = "closing";  // closing, -closing, forward, -forward, lateral, -lateral, any
  double min_cos = 0.3;            // keep points whose normal·facing >= min_cos
  double along_lo = 0, along_hi = 1;  // keep this fraction range along the forward axis
};

struct PartSpec {
  int slot = -1;
  std::vector<std::string> links;
  std::string frame_link;  // link whose frame orients the part (default: first of links)
  Eigen::Vector3d forward = Eigen::Vector3d::Zero(), closing = Eigen::Vector3d::Zero();  // in frame_link's frame
  RegionSpec region;
  std::string where;  // "file: part <slot>" for messages
};

struct Annotation {
  std::string hand;
  std::string urdf;                 // meta key or path relative to the data folder
  bool right_handed = true;
  std::vector<PartSpec> parts;      // wrist first, then in schema order
  std::filesystem::path file;
};

}  // namespace funco
