#pragma once
// What the mpirun ranks exchange (docs/scaling.md): items packed field by field into bytes, every number copied
// exactly, and gathered to rank 0 in rank order. A type's fields are listed once, in a function template
// `fields(IO& io, R& r)` that calls io.raw / io.str / io.opt / io.vec for each field: the same list packs (Packer,
// R const) and unpacks (Unpacker), so the two cannot drift apart.
#include <cstdint>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "pipeline/dist/distributed.hpp"

namespace funco::dist {

struct Packer {
  std::string bytes;
  template <class T>
  void raw(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void str(const std::string& v) { raw(uint64_t(v.size())), bytes += v; }
  template <class T>
  void opt(const std::optional<T>& v) {
    raw(uint8_t(v.has_value()));
    if (v) raw(*v);
  }
  // A contiguous container of trivially copyable elements (std::vector, Eigen::VectorXd).
  template <class V>
  void vec(const V& v) {
    raw(uint64_t(v.size()));
    bytes.append(reinterpret_cast<const char*>(v.data()), size_t(v.size()) * sizeof(*v.data()));
  }
};

struct Unpacker {
  const std::string& bytes;
  size_t at = 0;
  bool done() const { return at >= bytes.size(); }
  template <class T>
  void raw(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    take(&v, sizeof v);
  }
  void str(std::string& v) {
    uint64_t n = 0;
    raw(n);
    need(n);
    v.assign(bytes, at, size_t(n)), at += size_t(n);
  }
  template <class T>
  void opt(std::optional<T>& v) {
    uint8_t has = 0;
    raw(has);
    v.reset();
    if (has) raw(v.emplace());
  }
  template <class V>
  void vec(V& v) {
    uint64_t n = 0;
    raw(n);
    need(n), need(n * sizeof(*v.data()));  // the first keeps the product from overflowing
    v.resize(decltype(v.size())(n));
    take(v.data(), size_t(n) * sizeof(*v.data()));
  }

 private:
  void need(uint64_t n) const {
    if (n > bytes.size() - at) throw std::runtime_error("dist: truncated data from a rank");
  }
  void take(void* p, size_t n) {
    need(n);
    if (n) std::memcpy(p, bytes.data() + at, n);
    at += n;
  }
};

// Every rank's items to rank 0, in rank order (rank 0's first): with contiguous shares (dist::shard) that is the
// order of the whole list. The other ranks get an empty vector; one process gets `mine` as it is.
// `fields(io, item)`: see above (a generic lambda forwarding to the type's fields template).
template <class T, class Fields>
std::vector<T> gather_items(const std::vector<T>& mine, Fields fields) {
  if (size() == 1) return mine;
  Packer p;
  for (const T& item : mine) fields(p, item);
  std::vector<T> all;
  for (const std::string& bytes : gather(p.bytes)) {
    Unpacker u{bytes};
    while (!u.done()) fields(u, all.emplace_back());
  }
  return all;
}

// `items` split over the ranks: each rank applies fn(part, first) to its contiguous share (dist::shard; `first` is the
// share's index in `items`, for record numbers and per-item seeds) and rank 0 gets the results of all shares in rank
// order, the others none (gather_items). One process: fn(items, 0), without a copy.
template <class T, class Fn, class Fields>
auto on_shares(const std::vector<T>& items, Fn fn, Fields fields) -> decltype(fn(items, size_t(0))) {
  if (size() == 1) return fn(items, size_t(0));
  const auto [a, b] = shard(int64_t(items.size()), rank(), size());
  decltype(fn(items, size_t(0))) mine;
  if (b > a) mine = fn(std::vector<T>(items.begin() + a, items.begin() + b), size_t(a));
  return gather_items(mine, fields);
}

}  // namespace funco::dist
