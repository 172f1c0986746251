#pragma once
// Test helpers shared by tests/data: a hand assembler for pickles and a tiny .pt archive builder.
#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "datasets/torch/zip.hpp"

namespace funco::test {

// Hand assembler for pickles, written from the pickletools opcode table (independent of our writer).
struct Asm {
  std::string b = std::string("\x80\x02", 2);
  Asm& op(uint8_t o) {
    b.push_back(char(o));
    return *this;
  }
  Asm& u8(uint8_t v) { return op(v); }
  Asm& u32(uint32_t v) {
    for (int i = 0; i < 4; ++i) b.push_back(char((v >> (8 * i)) & 0xff));
    return *this;
  }
  Asm& str(const std::string& s) {
    op('X').u32(uint32_t(s.size()));
    b += s;
    return *this;
  }
  Asm& k(uint8_t v) { return op('K').u8(v); }
  Asm& global(const std::string& m, const std::string& n) {
    op('c');
    b += m + "\n" + n + "\n";
    return *this;
  }
  Asm& ints(std::initializer_list<uint8_t> v) {  // tuple of small ints
    op('(');
    for (auto x : v) k(x);
    return op('t');
  }
  // _rebuild_tensor_v2(storage(key, numel), offset, size, stride, False, OrderedDict())
  Asm& long1(int64_t v) {  // LONG1: 8 little-endian two's-complement bytes
    op(0x8a).u8(8);
    for (int i = 0; i < 8; ++i) b.push_back(char((uint64_t(v) >> (8 * i)) & 0xff));
    return *this;
  }
  Asm& tensor(const std::string& storage_type, const std::string& key, uint8_t numel, int64_t offset,
              std::initializer_list<uint8_t> size, std::initializer_list<uint8_t> stride) {
    global("torch._utils", "_rebuild_tensor_v2").op('(');
    op('(').str("storage").global("torch", storage_type).str(key).str("cpu").k(numel).op('t').op('Q');
    if (offset >= 0 && offset < 256) k(uint8_t(offset));
    else long1(offset);
    ints(size).ints(stride).op(0x89).global("collections", "OrderedDict").op(')').op('R');
    return op('t').op('R');
  }
  std::string done() { return b + "."; }
};

inline std::string archive(const std::string& pkl, const std::vector<std::pair<std::string, std::string>>& records = {}) {
  zip::Writer w;
  w.add("archive/data.pkl", pkl);
  for (auto& [k, v] : records) w.add("archive/data/" + k, v);
  w.add("archive/version", "3\n");
  return w.finish();
}

template <class T> inline std::string raw(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}


}  // namespace funco::test
