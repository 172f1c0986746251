#pragma once
// A parametric hand built from primitives (URDF + annotation generated in code), so hand tests, the demo
// and the simulator tests run without the data folder.
#include <string>

#include "datasets/hand/annotation.hpp"
#include "models/hand/hand_model.hpp"

namespace funco {

struct ParametricHandSpec {
  int fingers = 3;          // non-thumb fingers (index, middle, ring, little in that order), 1..4
  bool thumb = true;
  double finger_length = 0.09;  // proximal + middle + distal
  double finger_radius = 0.009;
  double palm_width = 0.08, palm_length = 0.09, palm_thickness = 0.02;
  bool left = false;        // mirror image (thumb on the other side)
};

std::string parametric_hand_urdf(const ParametricHandSpec& spec);
std::string parametric_hand_annotation(const ParametricHandSpec& spec);
HandModel parametric_hand(const ParametricHandSpec& spec = {});
Annotation parametric_hand_annotation_parsed(const ParametricHandSpec& spec = {});

}  // namespace funco
