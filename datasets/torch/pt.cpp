#include "datasets/torch/pt.hpp"

#include <cctype>
#include <map>
#include <sstream>

#include "datasets/torch/pickle.hpp"
#include "datasets/torch/zip.hpp"
#include "pipeline/core/io.hpp"

namespace funco::pt {

PyValue load_bytes(std::string_view bytes, const std::string& where) {
  zip::Reader z(bytes, where);
  // The pickle lives at <archive>/data.pkl; every other record shares that prefix.
  std::string prefix;
  bool found = false;
  for (auto& e : z.entries()) {
    size_t slash = e.name.find('/');
    if (slash != std::string::npos && e.name.compare(slash + 1, std::string::npos, "data.pkl") == 0) {
      prefix = e.name.substr(0, slash + 1);
      found = true;
      break;
    }
  }
  if (!found) fail_input(where, "not a PyTorch archive (no <archive>/data.pkl record)");
  bool big = false;
  if (const zip::Entry* bo = z.find(prefix + "byteorder")) {
    std::string s = z.read(*bo);
    if (s == "big") big = true;
    else if (s != "little") fail_input(where, "byteorder record says '" + s + "'");
  }
  std::map<std::string, std::string> cache;
  StorageLoader loader = [&](const std::string& key) -> const std::string& {
    auto it = cache.find(key);
    if (it != cache.end()) return it->second;
    std::string name = prefix + "data/" + key;
    if (!z.find(name)) fail_input(where, "missing storage record '" + name + "'");
    return cache.emplace(key, z.read(name)).first->second;
  };
  return unpickle(z.read(prefix + "data.pkl"), where + ": " + prefix + "data.pkl", loader, big);
}

PyValue load(const std::filesystem::path& path) {
  std::string bytes = read_file(path);
  return load_bytes(bytes, path.string());
}

std::string save_bytes(const PyValue& v, const SaveOptions& opt) {
  std::string archive = opt.archive.empty() ? "archive" : opt.archive;
  for (char c : archive)
    if (c == '/' || c == '\\') throw std::invalid_argument("pt::save: archive name must not contain a slash");
  std::vector<std::string> storages;
  std::string pkl = pickle(v, storages);
  zip::Writer w(opt.force_zip64);
  // Same record order as torch.save.
  w.add(archive + "/data.pkl", pkl);
  w.add(archive + "/byteorder", "little");
  for (size_t i = 0; i < storages.size(); ++i) w.add(archive + "/data/" + std::to_string(i), storages[i]);
  w.add(archive + "/version", "3\n");
  return w.finish();
}

void save(const std::filesystem::path& path, const PyValue& v, const SaveOptions& opt) {
  SaveOptions o = opt;
  if (o.archive.empty()) {
    o.archive = path.stem().string();
    bool ok = !o.archive.empty();
    for (char c : o.archive) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.');
    if (!ok) o.archive = "archive";
  }
  write_file_atomic(path, save_bytes(v, o));
}

namespace {

// Caps the total output: a file whose containers share sub-trees would otherwise print exponentially much.
constexpr size_t kMaxNodes = 20000;

nlohmann::json describe(const PyValue& v, size_t max_items, size_t& budget) {
  using K = PyValue::Kind;
  if (budget == 0) return {{"type", "..."}};
  --budget;
  nlohmann::json j = {{"type", v.type_name()}};
  switch (v.kind()) {
    case K::Bool: j["value"] = v.as_bool(); break;
    case K::Int: j["value"] = v.as_int(); break;
    case K::Float: j["value"] = v.as_float(); break;
    case K::Str:
    case K::Global: j["value"] = v.as_str(); break;
    case K::Tensor: {
      const Tensor& t = v.as_tensor();
      j["dtype"] = dtype_name(t.dtype);
      j["shape"] = t.shape;
      break;
    }
    case K::List:
    case K::Tuple: {
      const auto& it = v.items();
      j["length"] = it.size();
      j["items"] = nlohmann::json::array();
      for (size_t i = 0; i < it.size() && i < max_items; ++i) j["items"].push_back(describe(it[i], max_items, budget));
      if (it.size() > max_items) j["more"] = it.size() - max_items;
      break;
    }
    case K::Dict: {
      const auto& it = v.as_dict().items;
      j["length"] = it.size();
      j["items"] = nlohmann::json::array();
      for (size_t i = 0; i < it.size() && i < max_items; ++i)
        j["items"].push_back({{"key", it[i].first.is_str() ? it[i].first.as_str() : it[i].first.repr()},
                              {"value", describe(it[i].second, max_items, budget)}});
      if (it.size() > max_items) j["more"] = it.size() - max_items;
      break;
    }
    default: break;
  }
  return j;
}

void text(const PyValue& v, size_t max_items, int indent, std::ostringstream& o, size_t& budget) {
  using K = PyValue::Kind;
  if (budget == 0) return;
  std::string pad(size_t(indent) * 2, ' ');
  auto head = [&](const PyValue& x) -> std::string {
    if (x.is_tensor()) {
      const Tensor& t = x.as_tensor();
      return std::string("tensor ") + dtype_name(t.dtype) + " " + t.shape_str();
    }
    if (x.is_sequence()) return std::string(x.type_name()) + " (" + std::to_string(x.size()) + " items)";
    if (x.is_dict()) return "dict (" + std::to_string(x.size()) + " keys)";
    return std::string(x.type_name()) + " " + x.repr();
  };
  if (v.is_sequence()) {
    const auto& it = v.items();
    for (size_t i = 0; i < it.size() && i < max_items; ++i) {
      if (budget == 0) {
        o << pad << "... (output truncated)\n";
        return;
      }
      --budget;
      o << pad << "[" << i << "] " << head(it[i]) << "\n";
      if (it[i].is_sequence() || it[i].is_dict()) text(it[i], max_items, indent + 1, o, budget);
    }
    if (it.size() > max_items) o << pad << "... (" << it.size() - max_items << " more)\n";
  } else if (v.is_dict()) {
    const auto& it = v.as_dict().items;
    for (size_t i = 0; i < it.size() && i < max_items; ++i) {
      if (budget == 0) {
        o << pad << "... (output truncated)\n";
        return;
      }
      --budget;
      o << pad << it[i].first.repr(80) << ": " << head(it[i].second) << "\n";
      const PyValue& x = it[i].second;
      if (x.is_sequence() || x.is_dict()) text(x, max_items, indent + 1, o, budget);
    }
    if (it.size() > max_items) o << pad << "... (" << it.size() - max_items << " more)\n";
  }
  (void)K::None;
}

}  // namespace

nlohmann::json describe_json(const PyValue& v, size_t max_items) {
  size_t budget = kMaxNodes;
  return describe(v, max_items, budget);
}

std::string describe_text(const PyValue& v, size_t max_items) {
  std::ostringstream o;
  if (v.is_tensor()) {
    o << "tensor " << dtype_name(v.as_tensor().dtype) << " " << v.as_tensor().shape_str() << "\n";
  } else if (v.is_sequence() || v.is_dict()) {
    o << v.type_name() << " (" << v.size() << (v.is_dict() ? " keys" : " items") << ")\n";
    size_t budget = kMaxNodes;
    text(v, max_items, 1, o, budget);
  } else {
    o << v.type_name() << " " << v.repr() << "\n";
  }
  return o.str();
}

}  // namespace funco::pt
