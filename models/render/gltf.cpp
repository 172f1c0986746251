#include "models/render/gltf.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace funco::gltf {

namespace {

constexpr uint32_t kMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kJsonChunk = 0x4E4F534A, kBinChunk = 0x004E4942;
constexpr int kFloat = 5126, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

void put_u32(std::string& s, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);  // glTF is little-endian, as are the machines we build for
  s.append(b, 4);
}

}  // namespace

int GlbWriter::add_accessor(const void* data, size_t bytes, size_t count, bool floats, const Eigen::Vector3f* lo,
                            const Eigen::Vector3f* hi, int target) {
  const size_t offset = bin_.size();
  bin_.append(static_cast<const char*>(data), bytes);
  bin_.resize((bin_.size() + 3) / 4 * 4, '\0');
  views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}, {"target", target}});
  nlohmann::json acc = {{"bufferView", views_.size() - 1}, {"componentType", floats ? kFloat : kUnsignedInt},
                        {"count", count}, {"type", floats ? "VEC3" : "SCALAR"}};
  if (lo && hi) acc["min"] = {(*lo)[0], (*lo)[1], (*lo)[2]}, acc["max"] = {(*hi)[0], (*hi)[1], (*hi)[2]};
  accessors_.push_back(std::move(acc));
  return int(accessors_.size()) - 1;
}

int GlbWriter::add_material(const Rgba& c) {
  nlohmann::json m = {{"pbrMetallicRoughness", {{"baseColorFactor", {c[0], c[1], c[2], c[3]}}, {"metallicFactor", 0.0},
                                                {"roughnessFactor", 0.8}}},
                      {"doubleSided", true}};
  if (c[3] < 1) m["alphaMode"] = "BLEND";
  materials_.push_back(std::move(m));
  return int(materials_.size()) - 1;
}

int GlbWriter::add_mesh(const std::string& name, const std::vector<Eigen::Vector3d>& vertices,
                        const std::vector<std::array<int, 3>>& triangles, const Rgba& colour) {
  if (vertices.empty()) throw std::invalid_argument("gltf mesh '" + name + "': no vertices");
  std::vector<float> pos;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(INFINITY), hi = -lo;
  for (const auto& v : vertices) {
    const Eigen::Vector3f f = v.cast<float>();
    pos.insert(pos.end(), {f.x(), f.y(), f.z()});
    lo = lo.cwiseMin(f), hi = hi.cwiseMax(f);
  }
  std::vector<uint32_t> idx;
  for (const auto& t : triangles)
    for (int k : t) {
      if (k < 0 || size_t(k) >= vertices.size()) throw std::invalid_argument("gltf mesh '" + name + "': triangle index out of range");
      idx.push_back(uint32_t(k));
    }
  Primitive p;
  p.name = name;
  p.positions = add_accessor(pos.data(), pos.size() * 4, vertices.size(), true, &lo, &hi, kArrayBuffer);
  if (!idx.empty()) p.indices = add_accessor(idx.data(), idx.size() * 4, idx.size(), false, nullptr, nullptr, kElementArrayBuffer);
  p.material = add_material(colour);
  nodes_.push_back(p);
  return int(nodes_.size()) - 1;
}

int GlbWriter::add_points(const std::string& name, const std::vector<Eigen::Vector3d>& points, const Rgba& colour) {
  int node = add_mesh(name, points, {}, colour);
  nodes_[size_t(node)].mode = 0;
  return node;
}

void GlbWriter::add_scene(const std::string& name, const std::vector<int>& nodes, const std::string& extras_json) {
  scenes_.push_back({name, nlohmann::json::parse(extras_json), nodes});
}

std::string GlbWriter::bytes() const {
  if (scenes_.empty()) throw std::invalid_argument("gltf: no scene");
  nlohmann::json j;
  j["asset"] = {{"version", "2.0"}, {"generator", generator_}};
  j["scene"] = 0;
  j["scenes"] = nlohmann::json::array();
  for (const auto& s : scenes_) {
    for (int n : s.nodes)
      if (n < 0 || size_t(n) >= nodes_.size()) throw std::invalid_argument("gltf scene '" + s.name + "': no node " + std::to_string(n));
    j["scenes"].push_back({{"name", s.name}, {"nodes", s.nodes}, {"extras", s.extras}});
  }
  j["nodes"] = nlohmann::json::array();
  j["meshes"] = nlohmann::json::array();
  for (size_t i = 0; i < nodes_.size(); ++i) {
    const Primitive& p = nodes_[i];
    nlohmann::json prim = {{"attributes", nlohmann::json::object()}, {"mode", p.mode}, {"material", p.material}};
    if (p.positions >= 0) prim["attributes"]["POSITION"] = p.positions;
    if (p.indices >= 0) prim["indices"] = p.indices;
    j["meshes"].push_back({{"name", p.name}, {"primitives", {prim}}});
    j["nodes"].push_back({{"name", p.name}, {"mesh", i}});
  }
  j["accessors"] = accessors_;
  j["bufferViews"] = views_;
  j["materials"] = materials_;
  if (!bin_.empty()) j["buffers"] = {{{"byteLength", bin_.size()}}};

  std::string json = j.dump();
  json.resize((json.size() + 3) / 4 * 4, ' ');  // the JSON chunk is padded with spaces
  std::string out;
  const size_t total = 12 + 8 + json.size() + (bin_.empty() ? 0 : 8 + bin_.size());
  put_u32(out, kMagic);
  put_u32(out, 2);
  put_u32(out, uint32_t(total));
  put_u32(out, uint32_t(json.size()));
  put_u32(out, kJsonChunk);
  out += json;
  if (!bin_.empty()) {
    put_u32(out, uint32_t(bin_.size()));
    put_u32(out, kBinChunk);
    out += bin_;
  }
  return out;
}

}  // namespace funco::gltf
