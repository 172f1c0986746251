#pragma once
// Pickle protocol 2, limited to what torch.save writes (see docs/formats.md for the opcode list).
// Anything outside that subset (other opcodes, other globals) is rejected with an InputError naming the
// opcode and its byte offset: a .pt file is data here, never code.
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "datasets/torch/value.hpp"

namespace funco::pt {

// Returns the raw bytes of the archive record data/<key>; InputError when it is missing.
using StorageLoader = std::function<const std::string&(const std::string& key)>;

// Decodes `bytes` (the archive's data.pkl). `where` prefixes every error ("f.pt: data.pkl").
// Storage bytes are little-endian unless big_endian is set (the archive's `byteorder` record).
PyValue unpickle(std::string_view bytes, const std::string& where, const StorageLoader& load_storage,
                 bool big_endian = false);

// Encodes `v` the way torch.save does (protocol 2, same opcodes). Each tensor becomes one storage,
// appended to `storages`; its key is its index there.
std::string pickle(const PyValue& v, std::vector<std::string>& storages);

}  // namespace funco::pt
