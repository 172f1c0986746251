#pragma once
// Per-item stage cache: <root>/<stage>/<item>.<ext> outputs plus <item>.manifest.json recording the key
// (stage version, input hashes, config hash) and each output's hash. An item is fresh only when the key
// matches and every output still hashes to what the manifest says, so truncated files get rebuilt. Opening one
// removes the temporaries killed runs left in its folder (remove_stale_temporaries, pipeline/core/io.hpp).
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace funco {

class StageCache {
 public:
  StageCache(std::filesystem::path root, std::string stage, int version);

  std::filesystem::path path(const std::string& item, const std::string& ext = ".bin") const;
  std::filesystem::path manifest_path(const std::string& item) const;

    // key: anything that determines the output and is cheap to compute up front (input file hashes, config).
  // deps: further input files only known after building (e.g. the meshes a URDF names); their hashes are
  // recorded at commit and re-checked by fresh().
  bool fresh(const std::string& item, const nlohmann::json& key) const;
  // Call after the outputs were written (atomically); the manifest is written last.
  void commit(const std::string& item, const nlohmann::json& key, const std::vector<std::filesystem::path>& outputs,
              const std::vector<std::filesystem::path>& deps = {}) const;

  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  std::string stage_;
  int version_;
};

}  // namespace funco
