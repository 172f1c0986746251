#include "pipeline/core/io.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace funco {

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail_input(path.string(), fs::exists(path) ? "cannot be read" : "file not found");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) fail_input(path.string(), "read error");
  return ss.str();
}

namespace {

const std::string& host_name() {
  static const std::string name = [] {
    char buf[256] = {0};
    return ::gethostname(buf, sizeof buf - 1) == 0 ? std::string(buf) : std::string("localhost");
  }();
  return name;
}

// A temporary of write_file_atomic ("<file>.tmp.<pid>[@<host>]") left by a process of this host that is gone.
bool is_stale_temporary(const std::string& name) {
  const size_t at = name.rfind(".tmp.");
  if (at == std::string::npos) return false;
  const std::string tail = name.substr(at + 5);
  const size_t sep = tail.find('@');
  const std::string pid = tail.substr(0, sep);
  if (pid.empty() || pid.size() > 9 || pid.find_first_not_of("0123456789") != std::string::npos) return false;
  if (sep != std::string::npos && tail.substr(sep + 1) != host_name()) return false;  // its pid means nothing here
  return ::kill(pid_t(std::stol(pid)), 0) != 0 && errno == ESRCH;
}

}  // namespace

void remove_stale_temporaries(const fs::path& dir, std::string_view of) {
  const std::string prefix = of.empty() ? std::string() : std::string(of) + ".tmp.";
  std::error_code ec;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0 || !is_stale_temporary(name)) continue;
    std::error_code gone;
    fs::remove(it->path(), gone);  // another process may have removed it first
  }
}

void write_file_atomic(const fs::path& path, std::string_view bytes) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  remove_stale_temporaries(path.has_parent_path() ? path.parent_path() : fs::path("."), path.filename().string());
  fs::path tmp = path;
  tmp += ".tmp." + std::to_string(::getpid()) + "@" + host_name();
  // A failed write is an internal failure (exit 1) naming the file and the system's reason ("No space left on
  // device"); the temporary is removed, so nothing partial stays behind and the old file is untouched.
  auto fail = [&](const char* what, int err, int fd) {
    if (fd >= 0) ::close(fd);
    std::error_code ec;
    fs::remove(tmp, ec);
    throw std::runtime_error(path.string() + ": " + what + " (" + std::strerror(err) + ")");
  };
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) fail("cannot create the temporary file", errno, -1);
  size_t done = 0;
  while (done < bytes.size()) {
    ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) fail("write failed", w < 0 ? errno : ENOSPC, fd);
    done += size_t(w);
  }
  if (::fsync(fd) != 0) fail("fsync failed", errno, fd);
  if (::close(fd) != 0) fail("close failed", errno, -1);
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fail("rename failed", ec.value(), -1);
}

// 64-bit multiply-xorshift hash over 8-byte words: fast, well mixed, not cryptographic.
uint64_t hash64(const void* data, size_t n, uint64_t seed) {
  const auto* p = static_cast<const unsigned char*>(data);
  const uint64_t k = 0x9E3779B97F4A7C15ull;
  uint64_t h = seed ^ (n * k);
  auto mix = [](uint64_t x) {
    x ^= x >> 31;
    x *= 0x7FB5D329728EA185ull;
    x ^= x >> 27;
    x *= 0x81DADEF4BC2DD44Dull;
    return x ^ (x >> 33);
  };
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = (h ^ mix(w + k)) * k + (h >> 29);
  }
  uint64_t tail = 0;
  std::memcpy(&tail, p + i, n - i);
  return mix(h ^ mix(tail + n));
}

uint64_t hash_file(const fs::path& path) {
  std::string s = read_file(path);
  return hash64(s);
}

std::string hex64(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

static constexpr char kBlobMagic[8] = {'F', 'U', 'N', 'C', 'O', 'B', 'L', 'B'};

void save_blob(const fs::path& path, std::string_view kind, uint32_t version, std::string_view payload) {
  BinWriter w;
  w.put_raw(kBlobMagic, 8);
  w.put_str(kind);
  w.put<uint32_t>(version);
  w.put<uint64_t>(payload.size());
  w.put<uint64_t>(hash64(payload));
  w.put_raw(payload.data(), payload.size());
  write_file_atomic(path, w.bytes());
}

std::string read_cache_file(const fs::path& path) {
  try {
    return read_file(path);
  } catch (const InputError& e) {
    throw CorruptCache(e.what());
  }
}

std::string load_blob(const fs::path& path, std::string_view kind, uint32_t version) {
  std::string bytes = read_cache_file(path);
  BinReader r(bytes, path.string());
  char magic[8];
  r.get_raw(magic, 8);
  if (std::memcmp(magic, kBlobMagic, 8) != 0) throw CorruptCache(path.string() + ": not a funco cache file");
  std::string k = r.get_str();
  if (k != kind) throw CorruptCache(path.string() + ": holds '" + k + "', expected '" + std::string(kind) + "'");
  uint32_t v = r.get<uint32_t>();
  if (v != version)
    throw CorruptCache(path.string() + ": format version " + std::to_string(v) + ", expected " + std::to_string(version));
  uint64_t n = r.get<uint64_t>();
  uint64_t h = r.get<uint64_t>();
  // The size field is checked against the bytes the file holds before anything is allocated for it.
  const uint64_t left = bytes.size() - std::min<uint64_t>(bytes.size(), 8 + 8 + k.size() + 4 + 8 + 8);
  if (n != left)
    throw CorruptCache(path.string() + ": payload size field says " + std::to_string(n) + " bytes, the file holds " +
                       std::to_string(left) + (n > left ? " (truncated or damaged)" : " (trailing bytes after payload)"));
  std::string payload(bytes.substr(bytes.size() - left));
  if (hash64(payload) != h) throw CorruptCache(path.string() + ": checksum mismatch");
  return payload;
}

}  // namespace funco
