#include "models/hand/part_schema.hpp"

namespace funco {

const std::array<SlotInfo, kSlots>& slots() {
  using P = PartType;
  using D = Digit;
  static const std::array<SlotInfo, kSlots> s = {{
      {"wrist", P::Wrist, D::Wrist},
      {"thumb_metacarpal", P::Metacarpal, D::Thumb}, {"thumb_proximal", P::Proximal, D::Thumb},
      {"thumb_distal", P::Distal, D::Thumb}, {"thumb_tip", P::Tip, D::Thumb},
      {"index_metacarpal", P::Metacarpal, D::Index}, {"index_proximal", P::Proximal, D::Index},
      {"index_middle", P::Middle, D::Index}, {"index_distal", P::Distal, D::Index}, {"index_tip", P::Tip, D::Index},
      {"middle_metacarpal", P::Metacarpal, D::Middle}, {"middle_proximal", P::Proximal, D::Middle},
      {"middle_middle", P::Middle, D::Middle}, {"middle_distal", P::Distal, D::Middle}, {"middle_tip", P::Tip, D::Middle},
      {"ring_metacarpal", P::Metacarpal, D::Ring}, {"ring_proximal", P::Proximal, D::Ring},
      {"ring_middle", P::Middle, D::Ring}, {"ring_distal", P::Distal, D::Ring}, {"ring_tip", P::Tip, D::Ring},
      {"little_metacarpal", P::Metacarpal, D::Little}, {"little_proximal", P::Proximal, D::Little},
      {"little_middle", P::Middle, D::Little}, {"little_distal", P::Distal, D::Little}, {"little_tip", P::Tip, D::Little},
  }};
  return s;
}

int slot_index(const std::string& name) {
  for (int i = 0; i < kSlots; ++i)
    if (name == slots()[i].name) return i;
  return -1;
}

const char* digit_name(Digit d) {
  static const char* n[] = {"wrist", "thumb", "index", "middle", "ring", "little"};
  return n[int(d)];
}
const char* part_type_name(PartType t) {
  static const char* n[] = {"wrist", "metacarpal", "proximal", "middle", "distal", "tip"};
  return n[int(t)];
}

}  // namespace funco
