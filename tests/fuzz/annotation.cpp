// Hand annotation YAML (datasets/hand/annotation.hpp, schema in docs/annotation.md).
#include "datasets/hand/annotation.hpp"
#include "tests/fuzz/fuzz_target.hpp"

bool funco::fuzz::fuzz_one(std::string_view bytes) {
  return accepts([&] { parse_annotation(std::string(bytes), "fuzz.yaml"); });
}
