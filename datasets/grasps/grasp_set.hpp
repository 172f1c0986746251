#pragma once
// Compact binary grasp set (.fgs) for committing or caching big sets: a readable JSON manifest header
// (generator, version, seeds, counts) followed by the zlib-compressed records. Both are covered by a
// checksum; anything truncated, altered or inconsistent is a CorruptCache (an InputError) naming the file.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/grasps/record.hpp"

namespace funco::grasps {

struct GraspSetManifest {
  std::string generator;                  // e.g. "funco synth"
  std::string generator_version;          // e.g. stage version or git describe
  std::vector<uint64_t> seeds;            // seeds that produced the set
  nlohmann::json extra = nlohmann::json::object();  // free-form provenance (config hash, objects, ...)
  // Filled by the writer from the records, verified by the reader:
  int64_t total = 0;
  std::map<std::string, int64_t> counts;  // records per hand
};

struct GraspSet {
  GraspSetManifest manifest;
  std::vector<GraspRecord> records;
};

void write_grasp_set(const std::filesystem::path& path, const std::vector<GraspRecord>& records, GraspSetManifest manifest);
GraspSet read_grasp_set(const std::filesystem::path& path);
GraspSetManifest read_grasp_set_manifest(const std::filesystem::path& path);  // header only, no decompression

// In-memory forms behind the file functions.
std::string encode_grasp_set(const std::vector<GraspRecord>& records, GraspSetManifest manifest);
GraspSet decode_grasp_set(std::string_view bytes, const std::string& where);
// The file around an encoded record payload, with `manifest` as given: compressed, checksummed. encode_grasp_set's
// last step; the fuzz target reaches the record decoder through it (a mutated file mostly fails the checksum).
std::string seal_grasp_set(std::string_view payload, const GraspSetManifest& manifest);

}  // namespace funco::grasps
