#pragma once
// Minimal ZIP archive reader and writer: exactly what PyTorch's `.pt` container needs.
// Reader: central directory (with zip64), local headers, STORED and DEFLATE entries, CRC-32 check.
// Writer: STORED entries whose data start on a 64-byte boundary (PyTorch's layout, so torch.load can
// mmap them), zip64 records when sizes, offsets or the entry count need them.
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace funco::zip {

struct Entry {
  std::string name;
  uint16_t method = 0;  // 0 stored, 8 deflate
  uint32_t crc32 = 0;
  uint64_t compressed_size = 0, size = 0;
  uint64_t local_header_offset = 0;
};

// Parses the archive held in `bytes` (which must outlive the reader). `where` names the file in errors.
// Every structural problem (truncated archive, bad signature, entry outside the file) is an InputError.
class Reader {
 public:
  Reader(std::string_view bytes, std::string where);
  Reader(const Reader&) = delete;  // the name index points into entries_
  Reader& operator=(const Reader&) = delete;
  const std::vector<Entry>& entries() const { return entries_; }
  const Entry* find(std::string_view name) const;  // nullptr when absent
  // Decompressed contents, CRC-checked. InputError when absent, corrupt or unsupported.
  std::string read(const Entry& e) const;
  std::string read(std::string_view name) const;
  const std::string& where() const { return where_; }

 private:
  std::string_view payload(const Entry& e) const;  // raw (compressed) bytes of the entry
  std::string_view bytes_;
  std::string where_;
  std::vector<Entry> entries_;
  std::unordered_map<std::string_view, size_t> by_name_;  // views into entries_[i].name
};

class Writer {
 public:
  // force_zip64 writes zip64 records even for small archives (exercises that path in tests).
  explicit Writer(bool force_zip64 = false) : force_zip64_(force_zip64) {}
  // STORED (as torch.save writes) or DEFLATE; the entry's data start on a 64-byte boundary.
  void add(std::string_view name, std::string_view data, bool deflate = false);
  std::string finish();                                    // the archive bytes; the writer is then empty

 private:
  bool force_zip64_;
  std::string out_;
  std::vector<Entry> entries_;
};

uint32_t crc32(std::string_view data);

// Inflates `in` (raw deflate when `raw`, else a zlib stream) and checks it yields exactly `size` bytes. The output
// grows with what the stream really produces (at most twice that), never with the claimed `size`, so a damaged or
// hostile size field cannot make a reader allocate gigabytes before it finds out.
enum class Inflated { ok, damaged, shorter, longer };
Inflated inflate_exact(std::string_view in, uint64_t size, bool raw, std::string& out);
const char* describe(Inflated status);  // "deflate stream is damaged or truncated", ...

}  // namespace funco::zip
