// Binary glTF of a grasp, checked by an independent reader of the container: header, chunks, accessors inside their
// views, views inside the buffer, POSITION bounds equal to the data, indices inside their vertex arrays.
#include <gtest/gtest.h>

#include <cstring>

#include <nlohmann/json.hpp>

#include "datasets/hand/hand_registry.hpp"
#include "models/hand/grasp_gltf.hpp"
#include "models/render/gltf.hpp"

using namespace funco;
using Eigen::Vector3d;

namespace {

uint32_t u32(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

struct Glb {
  nlohmann::json json;
  std::string bin;
};

// Parses and checks the container; every failure is a test failure naming the rule.
Glb parse_glb(const std::string& b) {
  Glb g;
  EXPECT_GE(b.size(), 20u);
  EXPECT_EQ(u32(b, 0), 0x46546C67u) << "magic";
  EXPECT_EQ(u32(b, 4), 2u) << "version";
  EXPECT_EQ(u32(b, 8), b.size()) << "total length";
  const uint32_t json_len = u32(b, 12);
  EXPECT_EQ(u32(b, 16), 0x4E4F534Au) << "first chunk is JSON";
  EXPECT_EQ(json_len % 4, 0u) << "JSON chunk padded to 4";
  g.json = nlohmann::json::parse(b.substr(20, json_len));
  const size_t bin_at = 20 + json_len;
  if (bin_at < b.size()) {
    const uint32_t bin_len = u32(b, bin_at);
    EXPECT_EQ(u32(b, bin_at + 4), 0x004E4942u) << "second chunk is BIN";
    EXPECT_EQ(bin_at + 8 + bin_len, b.size());
    g.bin = b.substr(bin_at + 8, bin_len);
    EXPECT_EQ(g.json["buffers"][0]["byteLength"].get<size_t>(), g.bin.size());
  }
  EXPECT_EQ(g.json["asset"]["version"], "2.0");
  for (const auto& v : g.json["bufferViews"]) {
    EXPECT_EQ(v["byteOffset"].get<size_t>() % 4, 0u);
    EXPECT_LE(v["byteOffset"].get<size_t>() + v["byteLength"].get<size_t>(), g.bin.size());
  }
  for (const auto& a : g.json["accessors"]) {
    const auto& v = g.json["bufferViews"][a["bufferView"].get<size_t>()];
    const size_t elem = a["type"] == "VEC3" ? 12 : 4;
    EXPECT_LE(a["count"].get<size_t>() * elem, v["byteLength"].get<size_t>());
  }
  for (const auto& m : g.json["meshes"])
    for (const auto& p : m["primitives"]) {
      const auto& pos = g.json["accessors"][p["attributes"]["POSITION"].get<size_t>()];
      EXPECT_TRUE(pos.contains("min") && pos.contains("max")) << "POSITION needs min and max";
      if (!pos.contains("min") || !pos.contains("max")) continue;
      const auto& view = g.json["bufferViews"][pos["bufferView"].get<size_t>()];
      const size_t n = pos["count"];
      std::vector<float> xyz(3 * n);
      std::memcpy(xyz.data(), g.bin.data() + view["byteOffset"].get<size_t>(), 12 * n);
      for (int c = 0; c < 3; ++c) {
        float lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < n; ++i) lo = std::min(lo, xyz[3 * i + c]), hi = std::max(hi, xyz[3 * i + c]);
        EXPECT_EQ(pos["min"][c].get<float>(), lo);
        EXPECT_EQ(pos["max"][c].get<float>(), hi);
      }
      if (p.contains("indices")) {
        const auto& ia = g.json["accessors"][p["indices"].get<size_t>()];
        const auto& iv = g.json["bufferViews"][ia["bufferView"].get<size_t>()];
        for (size_t k = 0; k < ia["count"].get<size_t>(); ++k)
          EXPECT_LT(u32(g.bin, iv["byteOffset"].get<size_t>() + 4 * k), n);
      }
    }
  for (const auto& s : g.json["scenes"])
    for (const auto& n : s["nodes"]) EXPECT_LT(n.get<size_t>(), g.json["nodes"].size());
  return g;
}

double box_sdf(const Vector3d& half, const Vector3d& p) {
  const Vector3d q = p.cwiseAbs() - half;
  return q.cwiseMax(0).norm() + std::min(q.maxCoeff(), 0.0);
}

}  // namespace

TEST(Gltf, ATriangleAndPointsRoundTrip) {
  gltf::GlbWriter w("test");
  const int tri = w.add_mesh("tri", {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}}, {{0, 1, 2}}, {1, 0, 0, 1});
  const int pts = w.add_points("pts", {{0, 0, -1}, {3, 1, 1}}, {0, 1, 0, 1});
  w.add_scene("s", {tri, pts}, R"({"verdict": "held"})");
  const Glb g = parse_glb(w.bytes());
  EXPECT_EQ(g.json["meshes"][1]["primitives"][0]["mode"], 0);
  EXPECT_EQ(g.json["accessors"][0]["max"], nlohmann::json({1.0, 2.0, 0.0}));
  EXPECT_EQ(g.json["scenes"][0]["extras"]["verdict"], "held");
  EXPECT_THROW(gltf::GlbWriter("x").bytes(), std::invalid_argument);
  gltf::GlbWriter bad("x");
  EXPECT_THROW(bad.add_mesh("t", {{0, 0, 0}}, {{0, 1, 2}}, {1, 1, 1, 1}), std::invalid_argument);
}

// The parametric hand sunk into a box shows red and green points; moved well away it shows none. Every link with
// geometry and the object are nodes of each scene.
TEST(Gltf, GraspSceneHasEveryLinkTheObjectAndThePenetration) {
  LoadedHand h = load_hand({}, "parametric");
  const Vector3d half(0.03, 0.03, 0.03);
  const TriMesh box = make_box(2 * half);
  auto sdf = [&](const Vector3d& p) { return box_sdf(half, p); };
  size_t links_with_geometry = 0;
  for (const auto& l : h.model.links) links_with_geometry += !l.visual.vertices.empty() || !l.collision.vertices.empty();
  Pose inside;  // the wrist at the box centre: the palm is inside
  Pose away;
  away.t = Vector3d(1, 0, 0);
  const Eigen::VectorXd q = h.model.mid();
  for (const auto& [pose, expect_points] : {std::pair{inside, true}, std::pair{away, false}}) {
    const Glb g = parse_glb(grasp_glb(h.model, h.functional, pose, {{"grasp", q}, {"outer", h.model.lower}}, box, sdf));
    ASSERT_EQ(g.json["scenes"].size(), 2u);
    // Points: red where the hand is inside, green where it touches; a hand sunk through the box surface has both.
    const size_t nodes = g.json["scenes"][0]["nodes"].size();
    EXPECT_EQ(nodes, 1 + links_with_geometry + (expect_points ? 2 : 0));
    int penetrating = 0, contact = 0;
    for (const auto& m : g.json["meshes"]) {
      const std::string name = m["name"];
      if (m["primitives"][0]["mode"] != 0) continue;
      penetrating += name.ends_with("penetrating points");
      contact += name.ends_with("contact points");
    }
    EXPECT_EQ(penetrating, expect_points ? 2 : 0);  // one per scene
    EXPECT_EQ(contact, expect_points ? 2 : 0);
  }
}
