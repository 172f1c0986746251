#include "datasets/hand/procedural.hpp"

#include <sstream>

#include "datasets/hand/urdf_loader.hpp"

namespace funco {

// Conventions of the parametric hand (base frame "palm"): fingers point along +z, the palm faces +y
// (fingers curl toward +y), +x is toward the thumb for a right hand. Flexion joints rotate about -x so that
// positive angles close; abduction joints rotate about +y. Lower limits are the open pose.
namespace {

const char* kFingers[4] = {"index", "middle", "ring", "little"};

struct Writer {
  std::ostringstream s;
  Writer() { s.precision(17); }
  void link(const std::string& name, const std::string& geometry, const std::string& origin) {
    s << "  <link name=\"" << name << "\">\n";
    if (!geometry.empty())
      for (const char* tag : {"visual", "collision"})
        s << "    <" << tag << "><origin xyz=\"" << origin << "\" rpy=\"0 0 0\"/><geometry>" << geometry
          << "</geometry></" << tag << ">\n";
    s << "  </link>\n";
  }
  void joint(const std::string& name, const std::string& type, const std::string& parent, const std::string& child,
             const std::string& xyz, const std::string& rpy, const std::string& axis, double lo, double hi) {
    s << "  <joint name=\"" << name << "\" type=\"" << type << "\"><parent link=\"" << parent << "\"/><child link=\""
      << child << "\"/><origin xyz=\"" << xyz << "\" rpy=\"" << rpy << "\"/>";
    if (type != "fixed")
      s << "<axis xyz=\"" << axis << "\"/><limit lower=\"" << lo << "\" upper=\"" << hi
        << "\" effort=\"10\" velocity=\"1\"/>";
    s << "</joint>\n";
  }
};

std::string v3(double x, double y, double z) {
  std::ostringstream s;
  s.precision(17);
  s << x << " " << y << " " << z;
  return s.str();
}

std::string cylinder(double r, double len) {
  std::ostringstream s;
  s.precision(17);
  s << "<cylinder radius=\"" << r << "\" length=\"" << len << "\"/>";
  return s.str();
}

// One digit: optional knuckle (abduction) then three flexing phalanges and a tip.
void digit(Writer& w, const std::string& name, const ParametricHandSpec& sp, const std::string& xyz,
           const std::string& rpy, const double lengths[3]) {
  double r = sp.finger_radius;
  w.link(name + "_knuckle", "<sphere radius=\"" + std::to_string(r) + "\"/>", "0 0 0");
  w.joint(name + "_abd", "revolute", "palm", name + "_knuckle", xyz, rpy, "0 1 0", -0.3, 0.3);
  std::string parent = name + "_knuckle";
  const char* phal[3] = {"proximal", "middle", "distal"};
  for (int i = 0; i < 3; ++i) {
    std::string link = name + "_" + phal[i];
    w.link(link, cylinder(r, lengths[i]), v3(0, 0, lengths[i] / 2));
    w.joint(name + "_j" + std::to_string(i + 1), "revolute", parent, link, i == 0 ? "0 0 0" : v3(0, 0, lengths[i - 1]),
            "0 0 0", "-1 0 0", 0.0, 1.5);
    parent = link;
  }
  w.link(name + "_tip", "<sphere radius=\"" + std::to_string(r) + "\"/>", "0 0 0");
  w.joint(name + "_tip_joint", "fixed", parent, name + "_tip", v3(0, 0, lengths[2]), "0 0 0", "", 0, 0);
}

}  // namespace

std::string parametric_hand_urdf(const ParametricHandSpec& sp) {
  Writer w;
  w.s << "<?xml version=\"1.0\"?>\n<robot name=\"parametric_hand\">\n";
  w.link("palm", "<box size=\"" + v3(sp.palm_width, sp.palm_thickness, sp.palm_length) + "\"/>",
         v3(0, 0, sp.palm_length / 2));
  double side = sp.left ? -1 : 1;
  double L = sp.finger_length;
  const double lengths[3] = {0.42 * L, 0.33 * L, 0.25 * L};
  for (int f = 0; f < sp.fingers; ++f) {
    double x = side * (sp.palm_width / 2 - sp.palm_width * (f + 0.5) / std::max(sp.fingers, 1));
    digit(w, kFingers[f], sp, v3(x, 0, sp.palm_length), "0 0 0", lengths);
  }
  if (sp.thumb) {
    // Thumb on the side of the palm, tilted 45 deg outward (about y) so it opposes the fingers when it flexes.
    const double tl[3] = {0.38 * L * 0.8, 0.34 * L * 0.8, 0.28 * L * 0.8};
    digit(w, "thumb", sp, v3(side * sp.palm_width / 2, 0.0, 0.3 * sp.palm_length), v3(0, side * 0.785, 0), tl);
  }
  w.s << "</robot>\n";
  return w.s.str();
}

std::string parametric_hand_annotation(const ParametricHandSpec& sp) {
  std::ostringstream s;
  s << "hand: parametric\nchirality: " << (sp.left ? "left" : "right") << "\n"
    << "wrist:\n  links: [palm]\n  forward: [0, 0, 1]\n  closing: [0, 1, 0]\n"
    << "  region: {facing: closing, min_cos: 0.9}\n"
    << "digits:\n";
  auto emit = [&](const std::string& digit, bool thumb) {
    s << "  " << digit << ":\n    forward: [0, 0, 1]\n    closing: [0, 1, 0]\n    parts:\n";
    if (thumb) s << "      metacarpal: [thumb_proximal]\n      proximal: [thumb_middle]\n";
    else s << "      metacarpal: [" << digit << "_knuckle]\n      proximal: [" << digit << "_proximal]\n"
           << "      middle: [" << digit << "_middle]\n";
    s << "      distal: [" << digit << "_distal]\n"
      << "      tip: {links: [" << digit << "_tip], region: {facing: any}}\n";
  };
  if (sp.thumb) emit("thumb", true);
  for (int f = 0; f < sp.fingers; ++f) emit(kFingers[f], false);
  return s.str();
}

HandModel parametric_hand(const ParametricHandSpec& spec) {
  return load_hand_urdf_string(parametric_hand_urdf(spec), ".", "parametric", "<parametric hand>");
}

Annotation parametric_hand_annotation_parsed(const ParametricHandSpec& spec) {
  return parse_annotation(parametric_hand_annotation(spec), "<parametric annotation>");
}

}  // namespace funco
