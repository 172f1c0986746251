// Grasp JSONL (datasets/grasps/text_io.hpp): one JSON object per line.
#include "datasets/grasps/text_io.hpp"
#include "tests/fuzz/fuzz_target.hpp"

bool funco::fuzz::fuzz_one(std::string_view bytes) {
  return accepts([&] { grasps::parse_jsonl(bytes, "fuzz.jsonl"); });
}
