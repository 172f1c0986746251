#pragma once
// PyTorch `.pt` files (torch.save's zip container) read and written without Python:
//   <archive>/data.pkl       pickle protocol 2 of the saved object
//   <archive>/data/<key>     raw bytes of each storage referenced by the pickle
//   <archive>/byteorder      "little" or "big" (optional), <archive>/version ("3")
#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "datasets/torch/value.hpp"

namespace funco::pt {

// Loads a .pt file. Any problem (not a zip, truncated, bad CRC, unsupported opcode or global, storage
// out of range) is an InputError that names the file and what is wrong.
PyValue load(const std::filesystem::path& path);
PyValue load_bytes(std::string_view bytes, const std::string& where);

struct SaveOptions {
  std::string archive;       // top-level folder inside the zip; default: the file's stem (as torch.save)
  bool force_zip64 = false;  // write zip64 records even when not needed (tests)
};
// Writes `v` in the layout torch.save produces (torch.load reads it back). Atomic.
void save(const std::filesystem::path& path, const PyValue& v, const SaveOptions& opt = {});
std::string save_bytes(const PyValue& v, const SaveOptions& opt = {});

// Structure summary for inspection (`funco pt`): types, keys, tensor dtypes and shapes; containers
// longer than max_items show their first max_items entries and a count of the rest.
nlohmann::json describe_json(const PyValue& v, size_t max_items = 8);
std::string describe_text(const PyValue& v, size_t max_items = 8);

}  // namespace funco::pt
