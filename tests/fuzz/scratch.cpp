#include <fstream>

#include "pipeline/core/paths.hpp"
#include "tests/fuzz/fuzz_target.hpp"

namespace funco::fuzz {

std::filesystem::path scratch_file(const std::string& name, std::string_view bytes) {
  static const std::filesystem::path dir = make_temp_dir("fuzz");  // one per process: parallel runs do not collide
  std::filesystem::path path = dir / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
  return path;
}

}  // namespace funco::fuzz
