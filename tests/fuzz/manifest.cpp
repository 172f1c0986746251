// Stage cache manifest (pipeline/core/cache.hpp): StageCache::fresh reads <item>.manifest.json and re-hashes the
// outputs it lists; a manifest it cannot use means "rebuild" (false), so only a crash, a hang or an escaping
// exception is a finding. The item's output exists, so a manifest that names it gets as far as its hash.
#include "pipeline/core/cache.hpp"
#include "tests/fuzz/fuzz_target.hpp"

bool funco::fuzz::fuzz_one(std::string_view bytes) {
  const std::filesystem::path manifest = scratch_file("fuzz/item.manifest.json", bytes);
  scratch_file("fuzz/item.bin", "output");
  StageCache cache(manifest.parent_path().parent_path(), "fuzz", 1);
  return cache.fresh("item", {{"input", "fuzz"}});
}
