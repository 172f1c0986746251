#include "pipeline/core/paths.hpp"

#include <atomic>
#include <cstdlib>
#include <unistd.h>

#include "pipeline/core/error.hpp"

namespace fs = std::filesystem;

namespace funco {

static std::string env_or_empty(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::string(v) : std::string();
}

fs::path find_data_dir(const std::string& option) {
  if (!option.empty()) return fs::path(option);
  if (auto env = env_or_empty("FUNCO_DATA"); !env.empty()) return fs::path(env);
  for (fs::path candidate : {fs::path("../shared/data"), fs::path(FUNCO_SOURCE_DIR) / "../shared/data"}) {
    std::error_code ec;
    if (fs::is_directory(candidate, ec)) return fs::weakly_canonical(candidate);
  }
  return {};
}

fs::path require_data_dir(const std::string& option) {
  fs::path dir = find_data_dir(option);
  if (dir.empty())
    throw InputError("data folder not found: pass --data DIR or set FUNCO_DATA (default ../shared/data)");
  if (!fs::is_directory(dir)) fail_input(dir.string(), "data folder does not exist");
  return dir;
}

fs::path cache_dir(const std::string& option) {
  if (!option.empty()) return fs::path(option);
  if (auto env = env_or_empty("FUNCO_CACHE"); !env.empty()) return fs::path(env);
  return fs::path("cache");
}

fs::path make_temp_dir(const std::string& tag) {
  static std::atomic<int> counter{0};
  std::string base = env_or_empty("FUNCO_TEST_TMP");
  fs::path root = base.empty() ? fs::temp_directory_path() : fs::path(base);
  fs::path dir = root / (tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

}  // namespace funco
