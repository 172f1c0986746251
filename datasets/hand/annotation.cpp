#include "datasets/hand/annotation.hpp"

#include <algorithm>

#include <yaml-cpp/yaml.h>

#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco {

namespace {

struct Ctx {
  std::string file;
  [[noreturn]] void fail(const std::string& at, const std::string& what) const { fail_input(file, at + ": " + what); }
};

Eigen::Vector3d read_vec(const YAML::Node& n, const Ctx& c, const std::string& at) {
  if (!n.IsSequence() || n.size() != 3) c.fail(at, "expected a list of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    try {
      v[i] = n[i].as<double>();
    } catch (const YAML::Exception&) {
      c.fail(at, "expected a list of 3 numbers");
    }
  }
  if (!v.allFinite() || v.norm() < 1e-9) c.fail(at, "axis must be finite and non-zero");
  return v;
}

std::vector<std::string> read_links(const YAML::Node& n, const Ctx& c, const std::string& at) {
  std::vector<std::string> out;
  if (n.IsScalar()) out.push_back(n.as<std::string>());
  else if (n.IsSequence())
    for (const auto& e : n) {
      if (!e.IsScalar()) c.fail(at, "link names must be strings");
      out.push_back(e.as<std::string>());
    }
  else c.fail(at, "expected a link name or a list of link names");
  return out;
}

void check_keys(const YAML::Node& n, std::initializer_list<const char*> allowed, const Ctx& c, const std::string& at) {
  for (const auto& kv : n) {
    std::string k = kv.first.as<std::string>();
    if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; })) {
      std::string list;
      for (auto a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      c.fail(at, "unknown field '" + k + "' (expected one of: " + list + ")");
    }
  }
}

void read_region(const YAML::Node& n, RegionSpec& r, const Ctx& c, const std::string& at) {
  if (!n) return;
  if (!n.IsMap()) c.fail(at, "expected a map");
  check_keys(n, {"links", "facing", "min_cos", "along"}, c, at);
  if (n["links"]) r.links = read_links(n["links"], c, at + ".links");
  if (n["facing"]) {
    r.facing = n["facing"].as<std::string>();
    static const char* ok[] = {"closing", "-closing", "forward", "-forward", "lateral", "-lateral", "any"};
    if (std::none_of(std::begin(ok), std::end(ok), [&](const char* a) { return r.facing == a; }))
      c.fail(at + ".facing", "'" + r.facing + "' is not one of closing, -closing, forward, -forward, lateral, -lateral, any");
  }
  if (n["min_cos"]) {
    r.min_cos = n["min_cos"].as<double>();
    if (!(r.min_cos >= -1 && r.min_cos <= 1)) c.fail(at + ".min_cos", "must be in [-1, 1]");
  }
  if (n["along"]) {
    auto a = n["along"];
    if (!a.IsSequence() || a.size() != 2) c.fail(at + ".along", "expected [from, to] fractions");
    r.along_lo = a[0].as<double>();
    r.along_hi = a[1].as<double>();
    if (!(0 <= r.along_lo && r.along_lo < r.along_hi && r.along_hi <= 1)) c.fail(at + ".along", "need 0 <= from < to <= 1");
  }
}

struct Defaults {
  Eigen::Vector3d forward = Eigen::Vector3d::Zero(), closing = Eigen::Vector3d::Zero();
  RegionSpec region;
};

PartSpec read_part(const YAML::Node& n, int slot, const Defaults& d, const Ctx& c) {
  std::string at = std::string("part ") + slots()[slot].name;
  PartSpec p;
  p.slot = slot;
  p.where = c.file + ": " + at;
  p.forward = d.forward;
  p.closing = d.closing;
  p.region = d.region;
  if (n.IsMap()) {
    check_keys(n, {"links", "frame_link", "forward", "closing", "region"}, c, at);
    if (!n["links"]) c.fail(at, "missing field 'links'");
    p.links = read_links(n["links"], c, at + ".links");
    if (n["frame_link"]) p.frame_link = n["frame_link"].as<std::string>();
    if (n["forward"]) p.forward = read_vec(n["forward"], c, at + ".forward");
    if (n["closing"]) p.closing = read_vec(n["closing"], c, at + ".closing");
    read_region(n["region"], p.region, c, at + ".region");
  } else {
    p.links = read_links(n, c, at);
  }
  if (p.frame_link.empty()) {
    if (p.links.empty()) c.fail(at + ".links", "no links given (a part without links needs a frame_link)");
    p.frame_link = p.links.front();
  }
  if (p.forward.norm() == 0) c.fail(at + ".forward", "no forward axis (give it on the part or its digit)");
  if (p.closing.norm() == 0) c.fail(at + ".closing", "no closing axis (give it on the part or its digit)");
  return p;
}

}  // namespace

Annotation parse_annotation(const std::string& text, const std::string& where) {
  Ctx c{where};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail_input(where, "YAML syntax error at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!root.IsMap()) fail_input(where, "expected a YAML map at the top level");
  try {
    check_keys(root, {"hand", "urdf", "chirality", "region", "wrist", "digits"}, c, "top level");
    Annotation a;
    a.file = where;
    if (!root["hand"]) c.fail("top level", "missing field 'hand'");
    a.hand = root["hand"].as<std::string>();
    a.urdf = root["urdf"] ? root["urdf"].as<std::string>() : a.hand;
    std::string chir = root["chirality"] ? root["chirality"].as<std::string>() : "right";
    if (chir != "right" && chir != "left") c.fail("chirality", "must be 'right' or 'left', got '" + chir + "'");
    a.right_handed = chir == "right";
    Defaults top;
    read_region(root["region"], top.region, c, "region");
    if (!root["wrist"]) c.fail("top level", "missing field 'wrist'");
    a.parts.push_back(read_part(root["wrist"], 0, top, c));
    if (!root["digits"] || !root["digits"].IsMap()) c.fail("top level", "missing map 'digits'");
    std::vector<PartSpec> parts;
    for (const auto& kv : root["digits"]) {
      std::string digit = kv.first.as<std::string>();
      std::string at = "digits." + digit;
      const YAML::Node& dn = kv.second;
      if (!dn.IsMap()) c.fail(at, "expected a map");
      check_keys(dn, {"forward", "closing", "region", "parts"}, c, at);
      Defaults d = top;
      if (dn["forward"]) d.forward = read_vec(dn["forward"], c, at + ".forward");
      if (dn["closing"]) d.closing = read_vec(dn["closing"], c, at + ".closing");
      read_region(dn["region"], d.region, c, at + ".region");
      if (!dn["parts"] || !dn["parts"].IsMap()) c.fail(at, "missing map 'parts'");
      for (const auto& pk : dn["parts"]) {
        std::string slot_name = digit + "_" + pk.first.as<std::string>();
        int slot = slot_index(slot_name);
        if (slot <= 0) c.fail(at + ".parts", "unknown part '" + pk.first.as<std::string>() + "' for digit '" + digit +
                                              "' (slot '" + slot_name + "' is not in the schema)");
        parts.push_back(read_part(pk.second, slot, d, c));
      }
    }
    std::stable_sort(parts.begin(), parts.end(), [](auto& x, auto& y) { return x.slot < y.slot; });
    for (auto& p : parts) a.parts.push_back(std::move(p));
    return a;
  } catch (const YAML::Exception& e) {
    fail_input(where, "line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

Annotation load_annotation(const std::filesystem::path& file) { return parse_annotation(read_file(file), file.string()); }

}  // namespace funco
