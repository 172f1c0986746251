#include "training/checkpoint.hpp"

#include <cstring>

#include "pipeline/core/io.hpp"

namespace funco::nn {

namespace {
constexpr char kMagic[8] = {'F', 'U', 'N', 'C', 'O', 'C', 'K', 'P'};
constexpr int64_t kMaxDims = 16;
}  // namespace

const Tensor* Checkpoint::find(const std::string& name) const {
  for (auto& [n, t] : tensors)
    if (n == name) return &t;
  return nullptr;
}

void save_checkpoint(const std::filesystem::path& path, const Checkpoint& ck) {
  BinWriter w;
  w.put_raw(kMagic, 8);
  w.put<uint32_t>(kCheckpointVersion);
  w.put<uint32_t>(0);
  w.put_str(ck.config);
  w.put<uint64_t>(ck.tensors.size());
  uint64_t off = 0;
  for (auto& [name, t] : ck.tensors) {
    w.put_str(name);
    w.put<uint32_t>(uint32_t(t.dim()));
    for (int64_t d : t.shape()) w.put<int64_t>(d);
    w.put<uint64_t>(off);
    off += uint64_t(t.numel()) * sizeof(float);
  }
  w.put<uint64_t>(off);
  for (auto& [name, t] : ck.tensors) {
    Tensor c = t.contiguous();
    w.put_raw(c.data(), size_t(c.numel()) * sizeof(float));
  }
  std::string bytes = w.bytes();
  uint64_t h = hash64(bytes.data(), bytes.size());
  bytes.append(reinterpret_cast<const char*>(&h), sizeof h);
  write_file_atomic(path, bytes);
}

Checkpoint load_checkpoint(const std::filesystem::path& path) {
  const std::string where = path.string();
  std::string bytes = read_file(path);
  if (bytes.size() < 8 + 4 + 4 + 8) throw CorruptCache(where + ": truncated checkpoint (" + std::to_string(bytes.size()) + " bytes)");
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) throw CorruptCache(where + ": not a FunCo checkpoint (bad magic)");
  uint32_t version;
  std::memcpy(&version, bytes.data() + 8, 4);
  if (version != kCheckpointVersion)
    throw InputError(where + ": checkpoint version " + std::to_string(version) + ", this build reads version " +
                     std::to_string(kCheckpointVersion));
  uint64_t stored;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (hash64(bytes.data(), bytes.size() - 8) != stored)
    throw CorruptCache(where + ": checksum mismatch (file truncated or altered)");
  BinReader r(std::string_view(bytes.data(), bytes.size() - 8), where);
  char magic[8];
  r.get_raw(magic, 8);
  r.get<uint32_t>();
  r.get<uint32_t>();
  Checkpoint ck;
  ck.config = r.get_str();
  const uint64_t n = r.get<uint64_t>();
  if (n > bytes.size()) throw CorruptCache(where + ": tensor count out of range");
  struct Entry {
    std::string name;
    Shape shape;
    uint64_t off;
  };
  std::vector<Entry> table;
  for (uint64_t i = 0; i < n; ++i) {
    Entry e;
    e.name = r.get_str();
    uint32_t nd = r.get<uint32_t>();
    if (nd > kMaxDims) throw CorruptCache(where + ": tensor '" + e.name + "' has " + std::to_string(nd) + " dims");
    for (uint32_t d = 0; d < nd; ++d) {
      int64_t s = r.get<int64_t>();
      if (s < 0) throw CorruptCache(where + ": tensor '" + e.name + "' has a negative dimension");
      e.shape.push_back(s);
    }
    e.off = r.get<uint64_t>();
    table.push_back(std::move(e));
  }
  const uint64_t data_bytes = r.get<uint64_t>();
  std::string data(data_bytes > bytes.size() ? 0 : data_bytes, '\0');
  if (data_bytes > bytes.size()) throw CorruptCache(where + ": data section size out of range");
  r.get_raw(data.data(), data_bytes);
  if (!r.at_end()) throw CorruptCache(where + ": trailing bytes after the data section");
  uint64_t total = 0;  // bytes of all tensors: the writer lays them out apart, so they fit the data section together
  for (auto& e : table) {
    // The element count is multiplied out with overflow checks: a hostile shape must not wrap to a small size.
    uint64_t nb = sizeof(float);
    for (int64_t d : e.shape)
      if (__builtin_mul_overflow(nb, uint64_t(d), &nb) || nb > data_bytes)
        throw CorruptCache(where + ": tensor '" + e.name + "' of shape " + shape_str(e.shape) + " is larger than the data section");
    if (e.off > data_bytes || nb > data_bytes - e.off)
      throw CorruptCache(where + ": tensor '" + e.name + "' lies outside the data section");
    // Tensors sharing bytes would each be copied: a small file could claim its data many times over.
    if ((total += nb) > data_bytes)
      throw CorruptCache(where + ": tensors hold more bytes than the data section (" + std::to_string(data_bytes) + ")");
  }
  for (auto& e : table) {
    Tensor t = Tensor::empty(e.shape);
    std::memcpy(t.data(), data.data() + e.off, size_t(t.numel()) * sizeof(float));
    ck.tensors.emplace_back(e.name, std::move(t));
  }
  return ck;
}

void save_training_state(const std::filesystem::path& path, const std::string& config, const Module& model,
                         const Adam* optim) {
  Checkpoint ck;
  ck.config = config;
  for (auto& [n, p] : model.named_parameters()) ck.tensors.emplace_back("model." + n, p.value());
  if (optim)
    for (auto& [n, t] : optim->state()) ck.tensors.emplace_back("optim." + n, t);
  save_checkpoint(path, ck);
}

void load_model(const Checkpoint& ck, const Module& model, const std::string& where, const std::string& prefix) {
  for (auto& [n, p] : model.named_parameters()) {
    const Tensor* t = ck.find(prefix + n);
    if (!t) fail_input(where, "checkpoint has no parameter '" + n + "'");
    if (t->shape() != p.shape())
      fail_input(where, "parameter '" + n + "' has shape " + shape_str(t->shape()) + " in the checkpoint, model expects " +
                            shape_str(p.shape()));
    Var h = p;
    h.mutable_value().copy_from(*t);
  }
}

void load_optimizer(const Checkpoint& ck, Adam& optim, const std::string& where) {
  std::vector<std::pair<std::string, Tensor>> st;
  for (auto& [n, t] : ck.tensors)
    if (n.rfind("optim.", 0) == 0) st.emplace_back(n.substr(6), t);
  if (st.empty()) fail_input(where, "checkpoint holds no optimizer state");
  optim.load_state(st, where);
}

void save_weight_average(Checkpoint& ck, const WeightEma& ema) {
  for (size_t i = 0; i < ema.params().size(); ++i) ck.tensors.emplace_back("ema." + ema.params()[i].first, ema.shadows()[i]);
  ck.tensors.emplace_back("ema_steps", Tensor::scalar(float(ema.steps())));
}

bool has_weight_average(const Checkpoint& ck) { return ck.find("ema_steps") != nullptr; }

void load_weight_average(const Checkpoint& ck, WeightEma& ema, const std::string& where) {
  const Tensor* steps = ck.find("ema_steps");
  if (!steps) fail_input(where, "checkpoint holds no weight average");
  std::vector<Tensor> shadows;
  for (auto& [n, p] : ema.params()) {
    const Tensor* t = ck.find("ema." + n);
    if (!t) fail_input(where, "checkpoint has no averaged parameter '" + n + "'");
    shadows.push_back(t->clone());
  }
  ema.load(std::move(shadows), int64_t(steps->item()), where);
}

}  // namespace funco::nn
