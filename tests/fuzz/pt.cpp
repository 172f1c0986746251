// PyTorch .pt (datasets/torch) as the grasp readers use it: zip container, pickle, D(R,O)'s cmap_dataset layout.
// The bytes are read as a whole file, and as the data.pkl of a well-formed archive (with a few storages for its
// tensors to refer to): a mutated pickle inside a file fails the zip's CRC, so only the second reaches the unpickler.
#include "datasets/grasps/cmap.hpp"
#include "datasets/torch/pt.hpp"
#include "datasets/torch/zip.hpp"
#include "tests/fuzz/fuzz_target.hpp"

namespace {

// Accepted when the archive loads; D(R,O)'s layout is then checked on whatever it holds.
bool read_pt(std::string_view file, const std::string& where) {
  funco::pt::PyValue v;
  if (!funco::fuzz::accepts([&] { v = funco::pt::load_bytes(file, where); })) return false;
  funco::pt::describe_json(v);
  funco::fuzz::accepts([&] { funco::grasps::cmap_from_value(v, where); });
  return true;
}

std::string archive_around(std::string_view pickle) {
  funco::zip::Writer w;
  w.add("archive/data.pkl", pickle);
  for (int key = 0; key < 4; ++key) w.add("archive/data/" + std::to_string(key), std::string(64 << key, '\x01'));
  return w.finish();
}

}  // namespace

bool funco::fuzz::fuzz_one(std::string_view bytes) {
  read_pt(archive_around(bytes), "fuzz-pickle.pt");
  return read_pt(bytes, "fuzz.pt");
}
