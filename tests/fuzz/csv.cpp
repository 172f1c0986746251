// Grasp CSV (datasets/grasps/text_io.hpp): both layouts, chosen by the header line.
#include "datasets/grasps/text_io.hpp"
#include "tests/fuzz/fuzz_target.hpp"

bool funco::fuzz::fuzz_one(std::string_view bytes) {
  return accepts([&] { grasps::parse_csv(bytes, "fuzz.csv"); });
}
