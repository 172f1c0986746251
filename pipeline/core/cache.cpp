#include "pipeline/core/cache.hpp"

#include "pipeline/core/io.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace funco {

StageCache::StageCache(fs::path root, std::string stage, int version)
    : dir_(std::move(root) / stage), stage_(std::move(stage)), version_(version) {
  remove_stale_temporaries(dir_);
}

fs::path StageCache::path(const std::string& item, const std::string& ext) const { return dir_ / (item + ext); }
fs::path StageCache::manifest_path(const std::string& item) const { return dir_ / (item + ".manifest.json"); }

bool StageCache::fresh(const std::string& item, const json& key) const {
  std::error_code ec;
  if (!fs::exists(manifest_path(item), ec)) return false;
  try {
    json m = json::parse(read_file(manifest_path(item)));
    if (m.value("stage", "") != stage_ || m.value("version", -1) != version_ || m.at("key") != key) return false;
    for (auto& [name, hash] : m.at("outputs").items())
      if (!fs::exists(dir_ / name, ec) || hex64(hash_file(dir_ / name)) != hash.get<std::string>()) return false;
    if (m.contains("deps"))
      for (auto& [path, hash] : m.at("deps").items())
        if (!fs::exists(path, ec) || hex64(hash_file(path)) != hash.get<std::string>()) return false;
    return true;
  } catch (const std::exception&) {
    return false;  // unreadable manifest: rebuild
  }
}

void StageCache::commit(const std::string& item, const json& key, const std::vector<fs::path>& outputs,
                        const std::vector<fs::path>& deps) const {
  json outs = json::object(), dep = json::object();
  for (const auto& p : outputs) outs[p.filename().string()] = hex64(hash_file(p));
  for (const auto& p : deps) dep[fs::absolute(p).string()] = hex64(hash_file(p));
  json m = {{"stage", stage_}, {"version", version_}, {"item", item}, {"key", key}, {"outputs", outs}, {"deps", dep}};
  write_file_atomic(manifest_path(item), m.dump(2) + "\n");
}

}  // namespace funco
