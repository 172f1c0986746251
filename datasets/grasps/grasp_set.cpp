#include "datasets/grasps/grasp_set.hpp"

#include <zlib.h>

#include <cstring>
#include <unordered_map>

#include "datasets/torch/zip.hpp"
#include "pipeline/core/io.hpp"

namespace funco::grasps {
namespace {

constexpr char kMagic[8] = {'F', 'U', 'N', 'C', 'O', 'G', 'R', 'S'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kNoName = 0xffffffffu;
constexpr uint64_t kMaxJoints = 1024;

nlohmann::json manifest_json(const GraspSetManifest& m) {
  return {{"generator", m.generator}, {"generator_version", m.generator_version}, {"seeds", m.seeds},
          {"total", m.total},         {"counts", m.counts},                       {"extra", m.extra}};
}

GraspSetManifest manifest_from(const std::string& text, const std::string& where) {
  GraspSetManifest m;
  try {
    auto j = nlohmann::json::parse(text);
    m.generator = j.at("generator").get<std::string>();
    m.generator_version = j.at("generator_version").get<std::string>();
    m.seeds = j.at("seeds").get<std::vector<uint64_t>>();
    m.total = j.at("total").get<int64_t>();
    m.counts = j.at("counts").get<std::map<std::string, int64_t>>();
    m.extra = j.at("extra");
  } catch (const nlohmann::json::exception& e) {
    throw CorruptCache(where + ": malformed manifest (" + e.what() + ")");
  }
  return m;
}

struct Header {
  GraspSetManifest manifest;
  uint64_t raw_size = 0;
  std::string_view packed;
};

// magic, u32 version, u64 manifest length, manifest JSON, u64 raw size, u64 packed size,
// u64 hash64(manifest + packed), packed bytes.
Header parse_header(std::string_view bytes, const std::string& where) {
  BinReader r(bytes, where);
  char magic[8];
  r.get_raw(magic, 8);
  if (std::memcmp(magic, kMagic, 8) != 0) throw CorruptCache(where + ": not a funco grasp set (bad magic)");
  uint32_t v = r.get<uint32_t>();
  if (v != kVersion) throw CorruptCache(where + ": grasp set format version " + std::to_string(v) + ", expected " + std::to_string(kVersion));
  std::string manifest = r.get_str();
  Header h;
  h.raw_size = r.get<uint64_t>();
  uint64_t packed_size = r.get<uint64_t>();
  uint64_t hash = r.get<uint64_t>();
  size_t at = bytes.size() - std::min<size_t>(bytes.size(), packed_size);
  if (packed_size > bytes.size() || at != 8 + 4 + 8 + manifest.size() + 24)
    throw CorruptCache(where + ": truncated or padded grasp set (payload of " + std::to_string(packed_size) + " bytes does not end the file)");
  h.packed = bytes.substr(at);
  if (hash64(h.packed.data(), h.packed.size(), hash64(manifest)) != hash) throw CorruptCache(where + ": checksum mismatch (file altered or damaged)");
  h.manifest = manifest_from(manifest, where);
  return h;
}

}  // namespace

std::string encode_grasp_set(const std::vector<GraspRecord>& records, GraspSetManifest m) {
  m.total = int64_t(records.size());
  m.counts.clear();
  for (auto& r : records) ++m.counts[r.hand];
  // Names go to a table once; records refer to them by index.
  std::vector<std::string> names;
  std::unordered_map<std::string, uint32_t> index;
  auto id = [&](const std::string& s) -> uint32_t {
    if (s.empty()) return kNoName;
    auto [it, fresh] = index.emplace(s, uint32_t(names.size()));
    if (fresh) names.push_back(s);
    return it->second;
  };
  BinWriter rec;
  for (auto& r : records) {
    rec.put<uint32_t>(id(r.hand));
    rec.put<uint32_t>(id(r.object));
    rec.put<uint32_t>(id(r.method));
    rec.put<uint8_t>(uint8_t((r.seed ? 1 : 0) | (r.score ? 2 : 0)));
    rec.put<int64_t>(r.seed.value_or(0));
    rec.put<double>(r.score.value_or(0.0));
    Eigen::Quaterniond q(r.T_w.linear());
    double pose[7] = {r.T_w.translation().x(), r.T_w.translation().y(), r.T_w.translation().z(), q.w(), q.x(), q.y(), q.z()};
    rec.put_raw(pose, sizeof pose);
    rec.put<uint32_t>(uint32_t(r.q.size()));
    rec.put_raw(r.q.data(), size_t(r.q.size()) * sizeof(double));
  }
  BinWriter payload;
  payload.put<uint64_t>(names.size());
  for (auto& n : names) payload.put_str(n);
  payload.put<uint64_t>(records.size());
  payload.put_raw(rec.bytes().data(), rec.bytes().size());
  return seal_grasp_set(payload.bytes(), m);
}

std::string seal_grasp_set(std::string_view raw, const GraspSetManifest& m) {
  uLongf packed_len = compressBound(uLong(raw.size()));
  std::string packed(packed_len, '\0');
  if (compress2(reinterpret_cast<Bytef*>(packed.data()), &packed_len, reinterpret_cast<const Bytef*>(raw.data()),
                uLong(raw.size()), 6) != Z_OK)
    throw std::runtime_error("grasp set: zlib compress failed");
  packed.resize(packed_len);

  std::string manifest = manifest_json(m).dump();
  BinWriter out;
  out.put_raw(kMagic, 8);
  out.put<uint32_t>(kVersion);
  out.put_str(manifest);
  out.put<uint64_t>(raw.size());
  out.put<uint64_t>(packed.size());
  out.put<uint64_t>(hash64(packed.data(), packed.size(), hash64(manifest)));
  out.put_raw(packed.data(), packed.size());
  return out.bytes();
}

GraspSet decode_grasp_set(std::string_view bytes, const std::string& where) {
  Header h = parse_header(bytes, where);
  // deflate expands at most 1032:1, so a size field beyond that (it is outside the checksum) is damage, and is
  // refused at once. Below that the payload buffer grows only with what the stream yields (inflate_exact), so an
  // edited size field is never allocated: a stream that ends before it or runs past it is refused.
  if (h.raw_size > uint64_t(h.packed.size()) * 1032 + 1024)
    throw CorruptCache(where + ": implausible payload size (" + std::to_string(h.raw_size) + " bytes from " +
                       std::to_string(h.packed.size()) + " compressed)");
  std::string raw;
  if (zip::Inflated st = zip::inflate_exact(h.packed, h.raw_size, false, raw); st != zip::Inflated::ok)
    throw CorruptCache(where + ": compressed payload is damaged (" + zip::describe(st) + ", the header claims " +
                       std::to_string(h.raw_size) + " bytes)");

  GraspSet set;
  set.manifest = h.manifest;
  BinReader r(raw, where);
  uint64_t n_names = r.get<uint64_t>();
  if (n_names > raw.size()) throw CorruptCache(where + ": name table size out of range");
  std::vector<std::string> names(n_names);
  for (auto& n : names) n = r.get_str();
  auto name = [&](uint32_t i, bool optional) -> std::string {
    if (i == kNoName && optional) return "";
    if (i >= names.size()) throw CorruptCache(where + ": name index " + std::to_string(i) + " out of range");
    return names[i];
  };
  uint64_t n = r.get<uint64_t>();
  if (n > raw.size() / 60) throw CorruptCache(where + ": record count out of range");
  set.records.resize(n);
  std::map<std::string, int64_t> counts;
  for (uint64_t i = 0; i < n; ++i) {
    GraspRecord& g = set.records[i];
    g.hand = name(r.get<uint32_t>(), false);
    g.object = name(r.get<uint32_t>(), false);
    g.method = name(r.get<uint32_t>(), true);
    uint8_t flags = r.get<uint8_t>();
    int64_t seed = r.get<int64_t>();
    double score = r.get<double>();
    if (flags & 1) g.seed = seed;
    if (flags & 2) g.score = score;
    double pose[7];
    r.get_raw(pose, sizeof pose);
    Eigen::Quaterniond q(pose[3], pose[4], pose[5], pose[6]);
    if (std::abs(q.norm() - 1.0) > 1e-9) throw CorruptCache(where + ": record " + std::to_string(i) + " has a non-unit quaternion");
    g.T_w = Eigen::Isometry3d::Identity();
    g.T_w.linear() = q.normalized().toRotationMatrix();
    g.T_w.translation() = Eigen::Vector3d(pose[0], pose[1], pose[2]);
    uint32_t d = r.get<uint32_t>();
    if (d > kMaxJoints) throw CorruptCache(where + ": record " + std::to_string(i) + " claims " + std::to_string(d) + " joints");
    g.q.resize(d);
    r.get_raw(g.q.data(), d * sizeof(double));
    try {
      validate(g, where + ": record " + std::to_string(i));
    } catch (const InputError& e) {
      throw CorruptCache(e.what());
    }
    ++counts[g.hand];
  }
  if (!r.at_end()) throw CorruptCache(where + ": trailing bytes after the records");
  if (int64_t(n) != set.manifest.total || counts != set.manifest.counts)
    throw CorruptCache(where + ": records do not match the manifest counts (" + std::to_string(n) + " records, manifest says " +
                       std::to_string(set.manifest.total) + ")");
  return set;
}

void write_grasp_set(const std::filesystem::path& path, const std::vector<GraspRecord>& records, GraspSetManifest manifest) {
  require_hand_layout(records, path.string());
  for (size_t i = 0; i < records.size(); ++i) {
    validate(records[i], path.string() + ": record " + std::to_string(i));
    if (uint64_t(records[i].q.size()) > kMaxJoints) fail_input(path.string(), "record with more than 1024 joints");
  }
  write_file_atomic(path, encode_grasp_set(records, std::move(manifest)));
}

GraspSet read_grasp_set(const std::filesystem::path& path) {
  return decode_grasp_set(read_cache_file(path), path.string());
}

GraspSetManifest read_grasp_set_manifest(const std::filesystem::path& path) {
  std::string bytes = read_file(path);
  return parse_header(bytes, path.string()).manifest;
}

}  // namespace funco::grasps
