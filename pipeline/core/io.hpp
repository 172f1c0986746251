#pragma once
// File I/O with the guarantees every stage relies on: atomic writes, checked reads, checksummed blobs.
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "pipeline/core/error.hpp"

namespace funco {

std::string read_file(const std::filesystem::path& path);  // InputError naming the file on failure
std::string read_cache_file(const std::filesystem::path& path);  // the same failure as CorruptCache (rebuild it)
// Writes to path.tmp.<pid>@<host>, fsyncs, renames: readers see the old file or the whole new one. First removes the
// temporaries of path that killed runs on this host left (remove_stale_temporaries).
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);
// Removes the temporaries in `dir` (only those of the file named `of`, when given) whose process is gone: written on
// this host (or without a host, by older versions) by a pid that no longer runs. A live process's temporary, or one
// of another host sharing the folder, is never touched.
void remove_stale_temporaries(const std::filesystem::path& dir, std::string_view of = {});

uint64_t hash64(const void* data, size_t n, uint64_t seed = 0);
inline uint64_t hash64(std::string_view s) { return hash64(s.data(), s.size()); }
uint64_t hash_file(const std::filesystem::path& path);
std::string hex64(uint64_t h);

// Checksummed container for cache files: magic, kind tag, format version, payload size, payload hash.
// load_blob throws CorruptCache for anything truncated, mismatched or altered.
void save_blob(const std::filesystem::path& path, std::string_view kind, uint32_t version, std::string_view payload);
std::string load_blob(const std::filesystem::path& path, std::string_view kind, uint32_t version);

// Little binary serialiser used inside blobs. Reader bounds-checks every read.
class BinWriter {
 public:
  template <class T> void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    buf_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <class T> void put_vec(const std::vector<T>& v) {
    put<uint64_t>(v.size());
    buf_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void put_raw(const void* p, size_t n) { buf_.append(static_cast<const char*>(p), n); }
  void put_str(std::string_view s) { put<uint64_t>(s.size()); buf_.append(s); }
  const std::string& bytes() const { return buf_; }

 private:
  std::string buf_;
};

class BinReader {
 public:
  BinReader(std::string_view bytes, std::string where) : data_(bytes), where_(std::move(where)) {}
  template <class T> T get() {
    T v;
    std::memcpy(&v, take(sizeof(T)), sizeof(T));
    return v;
  }
  template <class T> std::vector<T> get_vec(size_t max_items = size_t(1) << 32) {
    uint64_t n = get<uint64_t>();
    if (n > max_items || n * sizeof(T) > data_.size() - pos_) throw CorruptCache(where_ + ": array length out of range");
    std::vector<T> v(n);
    get_raw(v.data(), n * sizeof(T));
    return v;
  }
  void get_raw(void* p, size_t n) {
    const char* src = take(n);
    if (n) std::memcpy(p, src, n);  // an empty vector's data() may be null: memcpy(nullptr, ..., 0) is undefined
  }
  std::string get_str() {
    uint64_t n = get<uint64_t>();
    if (n > data_.size() - pos_) throw CorruptCache(where_ + ": string length out of range");
    return std::string(take(n), n);
  }
  bool at_end() const { return pos_ == data_.size(); }
  const std::string& where() const { return where_; }

 private:
  const char* take(size_t n) {
    if (n > data_.size() - pos_) throw CorruptCache(where_ + ": truncated (needs " + std::to_string(n) + " more bytes)");
    const char* p = data_.data() + pos_;
    pos_ += n;
    return p;
  }
  std::string_view data_;
  size_t pos_ = 0;
  std::string where_;
};

}  // namespace funco
