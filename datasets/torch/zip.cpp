#include "datasets/torch/zip.hpp"

#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "pipeline/core/error.hpp"

namespace funco::zip {
namespace {

constexpr uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEocdSig = 0x06054b50;
constexpr uint32_t kZip64EocdSig = 0x06064b50, kZip64LocatorSig = 0x07064b50;
constexpr size_t kAlign = 64;  // PyTorch aligns every record's data to 64 bytes

// Little-endian field reader over the archive with bounds checks that name the structure being read.
struct Cursor {
  std::string_view b;
  size_t pos;
  const std::string& where;
  const char* what;
  void need(size_t n) const {
    if (pos > b.size() || n > b.size() - pos)
      fail_input(where, std::string("truncated zip archive (") + what + " at offset " + std::to_string(pos) + ")");
  }
  template <class T> T get() {
    need(sizeof(T));
    T v = 0;
    for (size_t i = 0; i < sizeof(T); ++i) v |= T(uint8_t(b[pos + i])) << (8 * i);
    pos += sizeof(T);
    return v;
  }
  std::string_view take(size_t n) {
    need(n);
    auto s = b.substr(pos, n);
    pos += n;
    return s;
  }
};

template <class T> void put(std::string& out, T v) {
  for (size_t i = 0; i < sizeof(T); ++i) out.push_back(char((uint64_t(v) >> (8 * i)) & 0xff));
}

}  // namespace

uint32_t crc32(std::string_view data) {
  return uint32_t(::crc32_z(0L, reinterpret_cast<const Bytef*>(data.data()), data.size()));
}

Inflated inflate_exact(std::string_view in, uint64_t size, bool raw, std::string& out) {
  out.clear();
  z_stream zs{};
  if (inflateInit2(&zs, raw ? -MAX_WBITS : MAX_WBITS) != Z_OK) throw std::runtime_error("zlib inflateInit2 failed");
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  size_t in_left = in.size(), produced = 0;
  out.resize(size_t(std::min<uint64_t>(size, std::max<uint64_t>(uint64_t(in.size()) * 4, uint64_t(1) << 16))));
  Inflated status = Inflated::damaged;
  for (;;) {
    if (produced == out.size() && out.size() < size) out.resize(size_t(std::min<uint64_t>(size, uint64_t(out.size()) * 2)));
    // Once `size` bytes are out, one spare byte tells a stream that ends there from one that goes on.
    const bool full = produced == out.size();
    Bytef spare = 0;
    // zlib counts in uInt: at most 1 GiB per call.
    const uInt in_chunk = uInt(std::min<size_t>(in_left, size_t(1) << 30));
    const uInt out_chunk = full ? 1 : uInt(std::min<size_t>(out.size() - produced, size_t(1) << 30));
    zs.avail_in = in_chunk;
    zs.next_out = full ? &spare : reinterpret_cast<Bytef*>(out.data()) + produced;
    zs.avail_out = out_chunk;
    const int rc = inflate(&zs, Z_NO_FLUSH);
    const size_t got = out_chunk - zs.avail_out;
    in_left -= in_chunk - zs.avail_in;
    if (full && got > 0) {
      status = Inflated::longer;
      break;
    }
    if (!full) produced += got;
    if (rc == Z_STREAM_END) {
      status = produced == size ? Inflated::ok : Inflated::shorter;
      break;
    }
    // Z_BUF_ERROR: no progress possible (the input ran out); anything else but Z_OK: a damaged stream.
    if (rc != Z_OK || (got == 0 && in_chunk == zs.avail_in)) break;
  }
  inflateEnd(&zs);
  out.resize(produced);
  return status;
}

const char* describe(Inflated status) {
  switch (status) {
    case Inflated::ok: return "complete";
    case Inflated::shorter: return "deflate stream shorter than its declared size";
    case Inflated::longer: return "deflate stream longer than its declared size";
    case Inflated::damaged: break;
  }
  return "deflate stream is damaged or truncated";
}

Reader::Reader(std::string_view bytes, std::string where) : bytes_(bytes), where_(std::move(where)) {
  if (bytes_.size() < 22) fail_input(where_, "not a zip archive (too short: " + std::to_string(bytes_.size()) + " bytes)");
  // The end-of-central-directory record sits in the last 22 + 65535 (comment) bytes.
  size_t eocd = std::string_view::npos;
  size_t lowest = bytes_.size() > 22 + 65535 ? bytes_.size() - 22 - 65535 : 0;
  for (size_t p = bytes_.size() - 22 + 1; p-- > lowest;) {
    if (std::memcmp(bytes_.data() + p, "PK\x05\x06", 4) == 0) {
      eocd = p;
      break;
    }
  }
  if (eocd == std::string_view::npos) {
    if (bytes_.size() >= 2 && uint8_t(bytes_[0]) == 0x80)
      fail_input(where_, "legacy (pre-1.6) torch.save format is not supported: re-save it with a current PyTorch");
    fail_input(where_, "not a zip archive or truncated (no end-of-central-directory record)");
  }
  Cursor c{bytes_, eocd + 4, where_, "end of central directory"};
  c.get<uint16_t>();  // this disk
  c.get<uint16_t>();  // disk with central directory
  c.get<uint16_t>();  // entries on this disk
  uint64_t count = c.get<uint16_t>();
  uint64_t cd_size = c.get<uint32_t>();
  uint64_t cd_offset = c.get<uint32_t>();
  if (count == 0xffff || cd_size == 0xffffffff || cd_offset == 0xffffffff) {
    if (eocd < 20) fail_input(where_, "zip64 archive without zip64 locator");
    Cursor l{bytes_, eocd - 20, where_, "zip64 locator"};
    if (l.get<uint32_t>() != kZip64LocatorSig) fail_input(where_, "zip64 archive without zip64 locator");
    l.get<uint32_t>();
    Cursor z{bytes_, size_t(std::min<uint64_t>(l.get<uint64_t>(), bytes_.size())), where_, "zip64 end of central directory"};
    if (z.get<uint32_t>() != kZip64EocdSig) fail_input(where_, "bad zip64 end-of-central-directory signature");
    z.get<uint64_t>();
    z.get<uint16_t>();
    z.get<uint16_t>();
    z.get<uint32_t>();
    z.get<uint32_t>();
    z.get<uint64_t>();
    count = z.get<uint64_t>();
    cd_size = z.get<uint64_t>();
    cd_offset = z.get<uint64_t>();
  }
  if (cd_offset > bytes_.size() || cd_size > bytes_.size() - cd_offset)
    fail_input(where_, "truncated zip archive (central directory at " + std::to_string(cd_offset) + " + " +
                           std::to_string(cd_size) + " lies past the end, file has " + std::to_string(bytes_.size()) + " bytes)");
  if (count > cd_size / 46) fail_input(where_, "corrupt zip archive (entry count " + std::to_string(count) + " does not fit)");
  Cursor d{bytes_, size_t(cd_offset), where_, "central directory"};
  entries_.reserve(count);
  for (uint64_t i = 0; i < count; ++i) {
    size_t at = d.pos;
    if (d.get<uint32_t>() != kCentralSig)
      fail_input(where_, "corrupt zip archive (bad central directory signature at offset " + std::to_string(at) + ")");
    Entry e;
    d.get<uint16_t>();
    d.get<uint16_t>();
    uint16_t flags = d.get<uint16_t>();
    e.method = d.get<uint16_t>();
    d.get<uint32_t>();  // time, date
    e.crc32 = d.get<uint32_t>();
    e.compressed_size = d.get<uint32_t>();
    e.size = d.get<uint32_t>();
    uint16_t name_len = d.get<uint16_t>(), extra_len = d.get<uint16_t>(), comment_len = d.get<uint16_t>();
    uint16_t disk = d.get<uint16_t>();
    d.get<uint16_t>();
    d.get<uint32_t>();
    e.local_header_offset = d.get<uint32_t>();
    e.name = std::string(d.take(name_len));
    Cursor x{d.take(extra_len), 0, where_, "zip64 extra field"};
    while (x.pos + 4 <= x.b.size()) {
      uint16_t id = x.get<uint16_t>(), len = x.get<uint16_t>();
      Cursor f{x.take(len), 0, where_, "zip64 extra field"};
      if (id != 0x0001) continue;
      if (e.size == 0xffffffff) e.size = f.get<uint64_t>();
      if (e.compressed_size == 0xffffffff) e.compressed_size = f.get<uint64_t>();
      if (e.local_header_offset == 0xffffffff) e.local_header_offset = f.get<uint64_t>();
      if (disk == 0xffff) f.get<uint32_t>();
    }
    d.take(comment_len);
    if (flags & 1) fail_input(where_, "zip entry '" + e.name + "' is encrypted (unsupported)");
    if (e.method != 0 && e.method != 8)
      fail_input(where_, "zip entry '" + e.name + "' uses compression method " + std::to_string(e.method) +
                             " (only stored and deflate are supported)");
    if (e.method == 0 && e.size != e.compressed_size)
      fail_input(where_, "corrupt zip entry '" + e.name + "' (stored with different sizes)");
    entries_.push_back(std::move(e));
  }
  // After the vector stops growing, so the name views stay valid. First entry wins on duplicates.
  for (size_t i = 0; i < entries_.size(); ++i) by_name_.emplace(entries_[i].name, i);
}

const Entry* Reader::find(std::string_view name) const {
  auto it = by_name_.find(name);
  return it == by_name_.end() ? nullptr : &entries_[it->second];
}

std::string_view Reader::payload(const Entry& e) const {
  if (e.local_header_offset > bytes_.size()) fail_input(where_, "truncated zip archive (entry '" + e.name + "' lies past the end)");
  Cursor c{bytes_, size_t(e.local_header_offset), where_, "local header"};
  if (c.get<uint32_t>() != kLocalSig)
    fail_input(where_, "corrupt zip archive (bad local header signature for '" + e.name + "' at offset " +
                           std::to_string(e.local_header_offset) + ")");
  c.pos += 22;
  uint16_t name_len = c.get<uint16_t>(), extra_len = c.get<uint16_t>();
  if (c.take(name_len) != e.name) fail_input(where_, "corrupt zip archive (local header name differs for '" + e.name + "')");
  c.take(extra_len);
  if (e.compressed_size > bytes_.size() - std::min(c.pos, bytes_.size()))
    fail_input(where_, "truncated zip archive (entry '" + e.name + "' needs " + std::to_string(e.compressed_size) +
                           " bytes at offset " + std::to_string(c.pos) + ")");
  return c.take(size_t(e.compressed_size));
}

std::string Reader::read(const Entry& e) const {
  std::string_view raw = payload(e);
  std::string out;
  if (e.method == 0) {
    out.assign(raw);
  } else {
    // deflate expands at most 1032:1: a larger claim is damage, refused at once. Below that, the output grows only
    // with what the stream yields (inflate_exact), so an inflated claim is not allocated either.
    if (e.size > uint64_t(raw.size()) * 1032 + 1024)
      fail_input(where_, "zip entry '" + e.name + "' claims " + std::to_string(e.size) + " bytes from " +
                             std::to_string(raw.size()) + " compressed (implausible)");
    if (Inflated st = inflate_exact(raw, e.size, true, out); st != Inflated::ok)
      fail_input(where_, "corrupt zip entry '" + e.name + "' (" + describe(st) + ")");
  }
  uint32_t crc = crc32(out);
  if (crc != e.crc32) {
    char buf[96];
    std::snprintf(buf, sizeof buf, " (CRC-32 %08x, expected %08x)", crc, e.crc32);
    fail_input(where_, "corrupt zip entry '" + e.name + "'" + buf);
  }
  return out;
}

std::string Reader::read(std::string_view name) const {
  const Entry* e = find(name);
  if (!e) fail_input(where_, "zip archive has no entry '" + std::string(name) + "'");
  return read(*e);
}

static std::string deflate_raw(std::string_view data) {
  z_stream zs{};
  if (deflateInit2(&zs, Z_BEST_COMPRESSION, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw std::runtime_error("zlib deflateInit2 failed");
  std::string out(deflateBound(&zs, uLong(data.size())), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = uInt(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = uInt(out.size());
  int rc = deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  if (rc != Z_STREAM_END) throw std::runtime_error("zlib deflate failed");
  return out;
}

void Writer::add(std::string_view name, std::string_view plain, bool deflate) {
  if (name.size() > 0xffff) throw std::invalid_argument("zip entry name too long");
  if (deflate && plain.size() >= (size_t(1) << 31)) throw std::invalid_argument("zip: deflate entries are limited to 2 GiB");
  std::string packed = deflate ? deflate_raw(plain) : std::string();
  std::string_view data = deflate ? std::string_view(packed) : plain;
  Entry e;
  e.name = std::string(name);
  e.method = deflate ? 8 : 0;
  e.crc32 = crc32(plain);
  e.size = plain.size();
  e.compressed_size = data.size();
  e.local_header_offset = out_.size();
  bool z64 = force_zip64_ || e.size >= 0xffffffffu;
  size_t base = out_.size() + 30 + name.size() + (z64 ? 20 : 0);
  size_t pad = (kAlign - (base + 4) % kAlign) % kAlign;  // padding inside an "FB" extra field, as PyTorch does
  put<uint32_t>(out_, kLocalSig);
  put<uint16_t>(out_, z64 ? 45 : 20);
  put<uint16_t>(out_, 1 << 11);  // UTF-8 names
  put<uint16_t>(out_, e.method);
  put<uint16_t>(out_, 0);
  put<uint16_t>(out_, 0x21);  // 1980-01-01
  put<uint32_t>(out_, e.crc32);
  put<uint32_t>(out_, z64 ? 0xffffffffu : uint32_t(e.compressed_size));
  put<uint32_t>(out_, z64 ? 0xffffffffu : uint32_t(e.size));
  put<uint16_t>(out_, uint16_t(name.size()));
  put<uint16_t>(out_, uint16_t((z64 ? 20 : 0) + 4 + pad));
  out_.append(name);
  if (z64) {
    put<uint16_t>(out_, 0x0001);
    put<uint16_t>(out_, 16);
    put<uint64_t>(out_, e.size);
    put<uint64_t>(out_, e.compressed_size);
  }
  put<uint16_t>(out_, 0x4246);  // "FB"
  put<uint16_t>(out_, uint16_t(pad));
  out_.append(pad, 'Z');
  out_.append(data);
  entries_.push_back(std::move(e));
}

std::string Writer::finish() {
  uint64_t cd_offset = out_.size();
  bool z64_all = force_zip64_ || entries_.size() >= 0xffff;
  for (auto& e : entries_) {
    bool z64 = force_zip64_ || e.size >= 0xffffffffu || e.compressed_size >= 0xffffffffu || e.local_header_offset >= 0xffffffffu;
    z64_all |= z64;
    put<uint32_t>(out_, kCentralSig);
    put<uint16_t>(out_, z64 ? 45 : 20);
    put<uint16_t>(out_, z64 ? 45 : 20);
    put<uint16_t>(out_, 1 << 11);
    put<uint16_t>(out_, e.method);
    put<uint16_t>(out_, 0);
    put<uint16_t>(out_, 0x21);
    put<uint32_t>(out_, e.crc32);
    put<uint32_t>(out_, z64 ? 0xffffffffu : uint32_t(e.compressed_size));
    put<uint32_t>(out_, z64 ? 0xffffffffu : uint32_t(e.size));
    put<uint16_t>(out_, uint16_t(e.name.size()));
    put<uint16_t>(out_, z64 ? 28 : 0);
    put<uint16_t>(out_, 0);  // comment
    put<uint16_t>(out_, 0);  // disk
    put<uint16_t>(out_, 0);
    put<uint32_t>(out_, 0);
    put<uint32_t>(out_, z64 ? 0xffffffffu : uint32_t(e.local_header_offset));
    out_.append(e.name);
    if (z64) {
      put<uint16_t>(out_, 0x0001);
      put<uint16_t>(out_, 24);
      put<uint64_t>(out_, e.size);
      put<uint64_t>(out_, e.compressed_size);
      put<uint64_t>(out_, e.local_header_offset);
    }
  }
  uint64_t cd_size = out_.size() - cd_offset;
  z64_all |= cd_offset >= 0xffffffffu || cd_size >= 0xffffffffu;
  if (z64_all) {
    uint64_t z64_offset = out_.size();
    put<uint32_t>(out_, kZip64EocdSig);
    put<uint64_t>(out_, 44);
    put<uint16_t>(out_, 45);
    put<uint16_t>(out_, 45);
    put<uint32_t>(out_, 0);
    put<uint32_t>(out_, 0);
    put<uint64_t>(out_, entries_.size());
    put<uint64_t>(out_, entries_.size());
    put<uint64_t>(out_, cd_size);
    put<uint64_t>(out_, cd_offset);
    put<uint32_t>(out_, kZip64LocatorSig);
    put<uint32_t>(out_, 0);
    put<uint64_t>(out_, z64_offset);
    put<uint32_t>(out_, 1);
  }
  put<uint32_t>(out_, kEocdSig);
  put<uint16_t>(out_, 0);
  put<uint16_t>(out_, 0);
  put<uint16_t>(out_, z64_all ? 0xffff : uint16_t(entries_.size()));
  put<uint16_t>(out_, z64_all ? 0xffff : uint16_t(entries_.size()));
  put<uint32_t>(out_, z64_all ? 0xffffffffu : uint32_t(cd_size));
  put<uint32_t>(out_, z64_all ? 0xffffffffu : uint32_t(cd_offset));
  put<uint16_t>(out_, 0);
  entries_.clear();
  return std::move(out_);
}

}  // namespace funco::zip
