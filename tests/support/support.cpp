#include "tests/support/support.hpp"

#include "pipeline/core/paths.hpp"

namespace funco::test {

std::filesystem::path data_dir() {
  static const std::filesystem::path dir = [] {
    auto d = find_data_dir();
    return std::filesystem::is_directory(d) ? d : std::filesystem::path();
  }();
  return dir;
}

}  // namespace funco::test
