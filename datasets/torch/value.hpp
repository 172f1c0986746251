#pragma once
// The Python value tree a PyTorch pickle decodes to: None, bool, int, float, str, list, tuple, dict
// (insertion-ordered), tensor, plus the two internal kinds the unpickler needs on its stack (a global
// such as torch.FloatStorage, a storage reference). Containers are shared on copy, as Python objects are,
// so memo references (BINGET) alias the same list/dict the way the pickle intends.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pipeline/core/error.hpp"

namespace funco::pt {

enum class DType : uint8_t { Float32, Float64, Int64, Int32, Int16, Int8, UInt8, Bool };
size_t dtype_size(DType d);
const char* dtype_name(DType d);  // "float32", "int64", ...
template <class T> constexpr DType dtype_of();
template <> constexpr DType dtype_of<float>() { return DType::Float32; }
template <> constexpr DType dtype_of<double>() { return DType::Float64; }
template <> constexpr DType dtype_of<int64_t>() { return DType::Int64; }
template <> constexpr DType dtype_of<int32_t>() { return DType::Int32; }
template <> constexpr DType dtype_of<int16_t>() { return DType::Int16; }
template <> constexpr DType dtype_of<int8_t>() { return DType::Int8; }
template <> constexpr DType dtype_of<uint8_t>() { return DType::UInt8; }
template <> constexpr DType dtype_of<bool>() { return DType::Bool; }

// A tensor materialised contiguously (row-major) in its native element type. The layout it had in the
// file (storage key, offset, strides) is kept for inspection only.
struct Tensor {
  DType dtype = DType::Float32;
  std::vector<int64_t> shape;
  std::vector<std::byte> bytes;  // numel() * dtype_size(dtype), row-major
  std::string storage_key;       // as read from the file (empty for tensors built in memory)
  int64_t storage_offset = 0;    // elements, as read
  std::vector<int64_t> strides;  // as read

  int64_t numel() const;
  size_t dim() const { return shape.size(); }
  std::string shape_str() const;  // "[236, 3]"

  // Typed view; InputError (prefixed by `where`) when the dtype differs.
  template <class T> std::span<const T> data(const std::string& where = "tensor") const {
    check_dtype(dtype_of<T>(), where);
    return {reinterpret_cast<const T*>(bytes.data()), size_t(numel())};
  }
  std::vector<double> to_doubles() const;  // any dtype, converted
  // 1-D → vector, 2-D → matrix (any dtype, converted to double); InputError on the wrong rank.
  Eigen::VectorXd to_vector(const std::string& where = "tensor") const;
  Eigen::MatrixXd to_matrix(const std::string& where = "tensor") const;

  template <class T> static Tensor from(std::vector<int64_t> shape, std::span<const T> values) {
    Tensor t;
    t.dtype = dtype_of<T>();
    t.shape = std::move(shape);
    if (size_t(t.numel()) != values.size()) throw std::invalid_argument("Tensor::from: shape does not match value count");
    t.bytes.resize(values.size() * sizeof(T));
    if constexpr (std::is_same_v<T, bool>) {
      for (size_t i = 0; i < values.size(); ++i) t.bytes[i] = std::byte(values[i] ? 1 : 0);
    } else if (!values.empty()) {
      std::memcpy(t.bytes.data(), values.data(), t.bytes.size());
    }
    return t;
  }
  template <class T> static Tensor from(std::vector<int64_t> shape, const std::vector<T>& values) {
    if constexpr (std::is_same_v<T, bool>) {  // std::vector<bool> has no data()
      std::unique_ptr<bool[]> tmp(new bool[values.size() + 1]);
      for (size_t i = 0; i < values.size(); ++i) tmp[i] = values[i];
      return from<bool>(std::move(shape), std::span<const bool>(tmp.get(), values.size()));
    } else {
      return from<T>(std::move(shape), std::span<const T>(values.data(), values.size()));
    }
  }

 private:
  void check_dtype(DType want, const std::string& where) const;
};

class PyValue;
struct PyDict {
  std::vector<std::pair<PyValue, PyValue>> items;
  std::unordered_map<std::string, size_t> index;  // canonical key repr → position
};

class PyValue {
 public:
  enum class Kind { None, Bool, Int, Float, Str, List, Tuple, Dict, Tensor, Global, Storage };

  PyValue() = default;  // None
  static PyValue boolean(bool b);
  static PyValue integer(int64_t i);
  static PyValue real(double f);
  static PyValue str(std::string s);
  static PyValue list(std::vector<PyValue> items = {});
  static PyValue tuple(std::vector<PyValue> items = {});
  static PyValue dict();
  static PyValue tensor(Tensor t);
  static PyValue global(std::string module, std::string name);  // text "module.name"
  // A reference to a storage record of the archive (only on the unpickler's stack).
  static PyValue storage(std::string key, DType dtype, int64_t numel);

  Kind kind() const { return kind_; }
  const char* type_name() const;  // Python spelling: "NoneType", "str", "tensor", ...
  bool is_none() const { return kind_ == Kind::None; }
  bool is_str() const { return kind_ == Kind::Str; }
  bool is_tensor() const { return kind_ == Kind::Tensor; }
  bool is_dict() const { return kind_ == Kind::Dict; }
  bool is_sequence() const { return kind_ == Kind::List || kind_ == Kind::Tuple; }

  // Checked accessors: InputError "<where>: expected X, got Y".
  bool as_bool(const std::string& where = "value") const;
  int64_t as_int(const std::string& where = "value") const;
  double as_float(const std::string& where = "value") const;  // int or float
  const std::string& as_str(const std::string& where = "value") const;      // str, global text, storage key
  const std::vector<PyValue>& items(const std::string& where = "value") const;  // list or tuple
  const PyDict& as_dict(const std::string& where = "value") const;
  const Tensor& as_tensor(const std::string& where = "value") const;
  DType storage_dtype() const { return dtype_; }
  int64_t storage_numel() const { return i_; }

  // Builders (mutate the shared container, as Python does).
  void append(PyValue v);                 // list
  void set(PyValue key, PyValue value);   // dict: insert or replace (keys: None/bool/int/float/str/tuple)
  const PyValue* find(std::string_view key) const;  // dict with str keys; nullptr when absent
  size_t size() const;                    // len() of list/tuple/dict/str
  // If this value is the only owner of its container (or `shared`), moves the container's elements (and dict keys)
  // to `out` and empties it. Lets a caller tear down a very deep tree iteratively instead of by recursion; `shared`
  // when no value of the tree survives, so that reference cycles are broken as well.
  void release_children(std::vector<PyValue>& out, bool shared = false);

  // Python-like repr for keys in paths and messages (strings quoted, long containers abbreviated).
  std::string repr(size_t max_len = 60) const;

 private:
  [[noreturn]] void fail_kind(const std::string& where, const char* expected) const;
  Kind kind_ = Kind::None;
  bool b_ = false;
  int64_t i_ = 0;
  double f_ = 0;
  DType dtype_ = DType::Float32;
  std::shared_ptr<std::string> s_;
  std::shared_ptr<std::vector<PyValue>> seq_;
  std::shared_ptr<PyDict> dict_;
  std::shared_ptr<const Tensor> tensor_;
};

// A position inside a value tree that remembers the file and the path to it, so that every failed
// expectation reads like "cmap_dataset.pt: metadata[3][0]: expected tensor, got str".
class PyCursor {
 public:
  PyCursor(const PyValue& v, std::string file, std::string path = "")
      : v_(&v), file_(std::move(file)), path_(std::move(path)) {}
  const PyValue& value() const { return *v_; }
  std::string where() const { return path_.empty() ? file_ : file_ + ": " + path_; }
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(const std::string& what) const { throw InputError(where() + ": " + what); }

  PyCursor operator[](std::string_view key) const;  // dict key (InputError listing keys when missing)
  PyCursor operator[](size_t i) const;              // list/tuple element
  PyCursor dict_value(size_t i) const;              // i-th value of a dict, path names its key
  bool has(std::string_view key) const;
  size_t size() const;  // list/tuple/dict length
  std::vector<std::string> keys() const;  // dict: str keys in order (InputError on other key types)

  bool boolean() const { return v_->as_bool(where()); }
  int64_t integer() const { return v_->as_int(where()); }
  double number() const { return v_->as_float(where()); }
  const std::string& str() const { return v_->as_str(where()); }
  const Tensor& tensor() const { return v_->as_tensor(where()); }
  // Tensor with an exact rank, and optionally exact sizes (-1 = any) per dimension.
  const Tensor& tensor(std::initializer_list<int64_t> shape) const;

 private:
  const PyValue* v_;
  std::string file_, path_;
};

}  // namespace funco::pt
