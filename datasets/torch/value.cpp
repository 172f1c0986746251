#include "datasets/torch/value.hpp"

#include <cmath>
#include <cstdio>

namespace funco::pt {

size_t dtype_size(DType d) {
  switch (d) {
    case DType::Float64:
    case DType::Int64: return 8;
    case DType::Float32:
    case DType::Int32: return 4;
    case DType::Int16: return 2;
    case DType::Int8:
    case DType::UInt8:
    case DType::Bool: return 1;
  }
  return 1;
}

const char* dtype_name(DType d) {
  switch (d) {
    case DType::Float32: return "float32";
    case DType::Float64: return "float64";
    case DType::Int64: return "int64";
    case DType::Int32: return "int32";
    case DType::Int16: return "int16";
    case DType::Int8: return "int8";
    case DType::UInt8: return "uint8";
    case DType::Bool: return "bool";
  }
  return "?";
}

int64_t Tensor::numel() const {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return n;
}

std::string Tensor::shape_str() const {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

void Tensor::check_dtype(DType want, const std::string& where) const {
  if (dtype != want)
    throw InputError(where + ": expected a " + dtype_name(want) + " tensor, got " + dtype_name(dtype) + " " + shape_str());
}

std::vector<double> Tensor::to_doubles() const {
  size_t n = size_t(numel());
  std::vector<double> out(n);
  auto conv = [&](auto tag) {
    using T = decltype(tag);
    for (size_t i = 0; i < n; ++i) {
      T v;
      std::memcpy(&v, bytes.data() + i * sizeof(T), sizeof(T));
      out[i] = double(v);
    }
  };
  switch (dtype) {
    case DType::Float32: conv(float{}); break;
    case DType::Float64: conv(double{}); break;
    case DType::Int64: conv(int64_t{}); break;
    case DType::Int32: conv(int32_t{}); break;
    case DType::Int16: conv(int16_t{}); break;
    case DType::Int8: conv(int8_t{}); break;
    case DType::UInt8: conv(uint8_t{}); break;
    case DType::Bool: conv(uint8_t{}); break;
  }
  return out;
}

Eigen::VectorXd Tensor::to_vector(const std::string& where) const {
  if (dim() != 1) throw InputError(where + ": expected a 1-D tensor, got shape " + shape_str());
  auto v = to_doubles();
  return Eigen::Map<Eigen::VectorXd>(v.data(), Eigen::Index(v.size()));
}

Eigen::MatrixXd Tensor::to_matrix(const std::string& where) const {
  if (dim() != 2) throw InputError(where + ": expected a 2-D tensor, got shape " + shape_str());
  auto v = to_doubles();
  return Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(v.data(), shape[0], shape[1]);
}

PyValue PyValue::boolean(bool b) {
  PyValue v;
  v.kind_ = Kind::Bool;
  v.b_ = b;
  return v;
}
PyValue PyValue::integer(int64_t i) {
  PyValue v;
  v.kind_ = Kind::Int;
  v.i_ = i;
  return v;
}
PyValue PyValue::real(double f) {
  PyValue v;
  v.kind_ = Kind::Float;
  v.f_ = f;
  return v;
}
PyValue PyValue::str(std::string s) {
  PyValue v;
  v.kind_ = Kind::Str;
  v.s_ = std::make_shared<std::string>(std::move(s));
  return v;
}
PyValue PyValue::list(std::vector<PyValue> items) {
  PyValue v;
  v.kind_ = Kind::List;
  v.seq_ = std::make_shared<std::vector<PyValue>>(std::move(items));
  return v;
}
PyValue PyValue::tuple(std::vector<PyValue> items) {
  PyValue v = list(std::move(items));
  v.kind_ = Kind::Tuple;
  return v;
}
PyValue PyValue::dict() {
  PyValue v;
  v.kind_ = Kind::Dict;
  v.dict_ = std::make_shared<PyDict>();
  return v;
}
PyValue PyValue::tensor(Tensor t) {
  PyValue v;
  v.kind_ = Kind::Tensor;
  v.tensor_ = std::make_shared<const Tensor>(std::move(t));
  return v;
}
PyValue PyValue::global(std::string module, std::string name) {
  PyValue v = str(module + "." + name);
  v.kind_ = Kind::Global;
  return v;
}
PyValue PyValue::storage(std::string key, DType dtype, int64_t numel) {
  PyValue v = str(std::move(key));
  v.kind_ = Kind::Storage;
  v.dtype_ = dtype;
  v.i_ = numel;
  return v;
}

const char* PyValue::type_name() const {
  switch (kind_) {
    case Kind::None: return "NoneType";
    case Kind::Bool: return "bool";
    case Kind::Int: return "int";
    case Kind::Float: return "float";
    case Kind::Str: return "str";
    case Kind::List: return "list";
    case Kind::Tuple: return "tuple";
    case Kind::Dict: return "dict";
    case Kind::Tensor: return "tensor";
    case Kind::Global: return "global";
    case Kind::Storage: return "storage";
  }
  return "?";
}

void PyValue::fail_kind(const std::string& where, const char* expected) const {
  throw InputError(where + ": expected " + expected + ", got " + type_name());
}

bool PyValue::as_bool(const std::string& where) const {
  if (kind_ != Kind::Bool) fail_kind(where, "bool");
  return b_;
}
int64_t PyValue::as_int(const std::string& where) const {
  if (kind_ != Kind::Int) fail_kind(where, "int");
  return i_;
}
double PyValue::as_float(const std::string& where) const {
  if (kind_ == Kind::Int) return double(i_);
  if (kind_ != Kind::Float) fail_kind(where, "float");
  return f_;
}
const std::string& PyValue::as_str(const std::string& where) const {
  if (kind_ != Kind::Str && kind_ != Kind::Global && kind_ != Kind::Storage) fail_kind(where, "str");
  return *s_;
}
const std::vector<PyValue>& PyValue::items(const std::string& where) const {
  if (!is_sequence()) fail_kind(where, "list or tuple");
  return *seq_;
}
const PyDict& PyValue::as_dict(const std::string& where) const {
  if (kind_ != Kind::Dict) fail_kind(where, "dict");
  return *dict_;
}
const Tensor& PyValue::as_tensor(const std::string& where) const {
  if (kind_ != Kind::Tensor) fail_kind(where, "tensor");
  return *tensor_;
}

void PyValue::append(PyValue v) {
  if (kind_ != Kind::List) fail_kind("append", "list");
  seq_->push_back(std::move(v));
}

// Canonical text of a hashable key, so that equal Python keys replace each other in a dict.
static bool key_repr(const PyValue& k, std::string& out) {
  char buf[40];
  switch (k.kind()) {
    case PyValue::Kind::None: out += "N"; return true;
    case PyValue::Kind::Bool: out += k.as_bool() ? "i1" : "i0"; return true;  // True == 1 in Python
    case PyValue::Kind::Int: out += "i" + std::to_string(k.as_int()); return true;
    case PyValue::Kind::Float: {
      double f = k.as_float();
      if (f == std::floor(f) && std::fabs(f) < 9e18) {
        out += "i" + std::to_string(int64_t(f));  // 2.0 == 2
      } else {
        std::snprintf(buf, sizeof buf, "f%.17g", f);
        out += buf;
      }
      return true;
    }
    case PyValue::Kind::Str: out += "s" + std::to_string(k.as_str().size()) + ":" + k.as_str(); return true;
    case PyValue::Kind::Tuple:
      out += "t(";
      for (auto& e : k.items())
        if (!key_repr(e, out)) return false;
      out += ")";
      return true;
    default: return false;
  }
}

void PyValue::set(PyValue key, PyValue value) {
  if (kind_ != Kind::Dict) fail_kind("setitem", "dict");
  std::string r;
  if (!key_repr(key, r)) throw InputError(std::string("unhashable dict key of type ") + key.type_name());
  auto [it, inserted] = dict_->index.emplace(std::move(r), dict_->items.size());
  if (inserted) dict_->items.emplace_back(std::move(key), std::move(value));
  else dict_->items[it->second].second = std::move(value);
}

const PyValue* PyValue::find(std::string_view key) const {
  if (kind_ != Kind::Dict) return nullptr;
  std::string r = "s";
  r.append(std::to_string(key.size())).append(":").append(key);
  auto it = dict_->index.find(r);
  return it == dict_->index.end() ? nullptr : &dict_->items[it->second].second;
}

size_t PyValue::size() const {
  switch (kind_) {
    case Kind::List:
    case Kind::Tuple: return seq_->size();
    case Kind::Dict: return dict_->items.size();
    case Kind::Str: return s_->size();
    default: fail_kind("len", "list, tuple, dict or str");
  }
}

void PyValue::release_children(std::vector<PyValue>& out, bool shared) {
  if (seq_ && (shared || seq_.use_count() == 1)) {
    for (auto& v : *seq_) out.push_back(std::move(v));
    seq_->clear();
  }
  if (dict_ && (shared || dict_.use_count() == 1)) {
    for (auto& [k, v] : dict_->items) {
      out.push_back(std::move(k));
      out.push_back(std::move(v));
    }
    dict_->items.clear();
    dict_->index.clear();
  }
}

std::string PyValue::repr(size_t max_len) const {
  std::string s;
  char buf[40];
  switch (kind_) {
    case Kind::None: s = "None"; break;
    case Kind::Bool: s = b_ ? "True" : "False"; break;
    case Kind::Int: s = std::to_string(i_); break;
    case Kind::Float:
      std::snprintf(buf, sizeof buf, "%.17g", f_);
      s = buf;
      break;
    case Kind::Str: s = "'" + *s_ + "'"; break;
    case Kind::Global: s = "<global " + *s_ + ">"; break;
    case Kind::Storage: s = "<storage " + *s_ + ">"; break;
    case Kind::Tensor: s = std::string("tensor(") + dtype_name(tensor_->dtype) + ", " + tensor_->shape_str() + ")"; break;
    case Kind::List:
    case Kind::Tuple:
      s = kind_ == Kind::List ? "[" : "(";
      for (size_t i = 0; i < seq_->size() && s.size() < max_len; ++i) s += (i ? ", " : "") + (*seq_)[i].repr(max_len);
      if (kind_ == Kind::Tuple && seq_->size() == 1) s += ",";
      s += kind_ == Kind::List ? "]" : ")";
      break;
    case Kind::Dict: s = "{" + std::to_string(dict_->items.size()) + " items}"; break;
  }
  if (s.size() > max_len && max_len > 3) s = s.substr(0, max_len - 3) + "...";
  return s;
}

PyCursor PyCursor::operator[](std::string_view key) const {
  const PyDict& d = v_->as_dict(where());
  const PyValue* found = v_->find(key);
  std::string sub = path_.empty() ? std::string(key) : path_ + "['" + std::string(key) + "']";
  if (!found) {
    std::string known;
    for (size_t i = 0; i < d.items.size() && i < 12; ++i) known += (i ? ", " : "") + d.items[i].first.repr(40);
    if (d.items.size() > 12) known += ", ...";
    fail("missing key '" + std::string(key) + "' (keys: " + (known.empty() ? "none" : known) + ")");
  }
  return PyCursor(*found, file_, sub);
}

PyCursor PyCursor::operator[](size_t i) const {
  const auto& items = v_->items(where());
  if (i >= items.size()) fail("index " + std::to_string(i) + " out of range (length " + std::to_string(items.size()) + ")");
  return PyCursor(items[i], file_, path_ + "[" + std::to_string(i) + "]");
}

PyCursor PyCursor::dict_value(size_t i) const {
  const PyDict& d = v_->as_dict(where());
  if (i >= d.items.size()) fail("item " + std::to_string(i) + " out of range (length " + std::to_string(d.items.size()) + ")");
  const PyValue& k = d.items[i].first;
  std::string ks = k.is_str() ? k.as_str() : k.repr(40);
  return PyCursor(d.items[i].second, file_, path_.empty() ? ks : path_ + "[" + k.repr(40) + "]");
}

bool PyCursor::has(std::string_view key) const {
  v_->as_dict(where());
  return v_->find(key) != nullptr;
}

size_t PyCursor::size() const {
  if (v_->is_dict()) return v_->as_dict().items.size();
  return v_->items(where()).size();
}

std::vector<std::string> PyCursor::keys() const {
  std::vector<std::string> out;
  for (auto& [k, v] : v_->as_dict(where()).items) {
    if (!k.is_str()) fail(std::string("expected str keys, got a key of type ") + k.type_name());
    out.push_back(k.as_str());
  }
  return out;
}

const Tensor& PyCursor::tensor(std::initializer_list<int64_t> shape) const {
  const Tensor& t = tensor();
  bool ok = t.dim() == shape.size();
  size_t i = 0;
  for (int64_t s : shape) {
    ok = ok && (s < 0 || t.shape[i] == s);
    ++i;
  }
  if (!ok) {
    std::string want = "[";
    i = 0;
    for (int64_t s : shape) want += (i++ ? ", " : "") + (s < 0 ? std::string("*") : std::to_string(s));
    fail("expected tensor of shape " + want + "], got " + t.shape_str());
  }
  return t;
}

}  // namespace funco::pt
