// Binary grasp set (.fgs, datasets/grasps/grasp_set.hpp). The bytes are read as a whole file, and sealed as the
// record payload of one: a mutated file almost always fails its checksum, so only the second reaches the decoder.
#include "datasets/grasps/grasp_set.hpp"
#include "tests/fuzz/fuzz_target.hpp"

bool funco::fuzz::fuzz_one(std::string_view bytes) {
  const bool ok = accepts([&] { grasps::decode_grasp_set(bytes, "fuzz.fgs"); });
  grasps::GraspSetManifest manifest;
  manifest.generator = "fuzz";
  accepts([&] { grasps::decode_grasp_set(grasps::seal_grasp_set(bytes, manifest), "fuzz-payload.fgs"); });
  return ok;
}
