#include "datasets/torch/pickle.hpp"

#include <algorithm>
#include <bit>
#include <cstdio>
#include <cstring>
#include <unordered_map>
#include <unordered_set>

namespace funco::pt {
namespace {

// Opcodes (pickletools names).
enum Op : uint8_t {
  MARK = '(', STOP = '.', POP = '0', POP_MARK = '1', DUP = '2', BINFLOAT = 'G', BININT = 'J', BININT1 = 'K',
  BININT2 = 'M', NONE = 'N', BINPERSID = 'Q', REDUCE = 'R', BINSTRING = 'T', SHORT_BINSTRING = 'U',
  BINUNICODE = 'X', APPEND = 'a', BUILD = 'b', GLOBAL = 'c', DICT = 'd', APPENDS = 'e', BINGET = 'h',
  LONG_BINGET = 'j', LIST = 'l', BINPUT = 'q', LONG_BINPUT = 'r', SETITEM = 's', TUPLE = 't', SETITEMS = 'u',
  EMPTY_DICT = '}', EMPTY_LIST = ']', EMPTY_TUPLE = ')', PROTO = 0x80, NEWOBJ = 0x81, TUPLE1 = 0x85,
  TUPLE2 = 0x86, TUPLE3 = 0x87, NEWTRUE = 0x88, NEWFALSE = 0x89, LONG1 = 0x8a, SHORT_BINUNICODE = 0x8c,
  BINUNICODE8 = 0x8d, MEMOIZE = 0x94, FRAME = 0x95, STACK_GLOBAL = 0x93,
};

struct StorageType {
  const char* name;
  DType dtype;
};
// Legacy typed storages (what torch.save names) and dtype objects (newer files) that map to our dtypes.
constexpr StorageType kStorages[] = {
    {"FloatStorage", DType::Float32}, {"DoubleStorage", DType::Float64}, {"LongStorage", DType::Int64},
    {"IntStorage", DType::Int32},     {"ShortStorage", DType::Int16},    {"CharStorage", DType::Int8},
    {"ByteStorage", DType::UInt8},    {"BoolStorage", DType::Bool},      {"UntypedStorage", DType::UInt8},
    {"float32", DType::Float32},      {"float", DType::Float32},         {"float64", DType::Float64},
    {"double", DType::Float64},       {"int64", DType::Int64},           {"long", DType::Int64},
    {"int32", DType::Int32},          {"int", DType::Int32},             {"int16", DType::Int16},
    {"short", DType::Int16},          {"int8", DType::Int8},             {"uint8", DType::UInt8},
    {"bool", DType::Bool},
};
constexpr const char* kCallables[] = {
    "torch._utils._rebuild_tensor_v2", "torch._utils._rebuild_tensor", "torch._utils._rebuild_parameter",
    "torch._utils._rebuild_parameter_with_state", "collections.OrderedDict",
};

const StorageType* storage_type(const std::string& global) {
  if (global.rfind("torch.", 0) != 0) return nullptr;
  std::string n = global.substr(6);
  for (auto& s : kStorages)
    if (n == s.name) return &s;
  return nullptr;
}

std::string hex_byte(uint8_t b) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "0x%02x", b);
  return buf;
}

class Unpickler {
 public:
  Unpickler(std::string_view b, const std::string& where, const StorageLoader& load, bool big)
      : b_(b), where_(where), load_(load), big_(big) {}

  PyValue run() {
    while (true) {
      if (pos_ >= b_.size()) fail_at(b_.size(), "truncated pickle (ended before STOP)");
      op_pos_ = pos_;
      uint8_t op = uint8_t(b_[pos_++]);
      switch (op) {
        case PROTO: {
          uint8_t v = u<uint8_t>();
          if (v > 5) fail("unsupported pickle protocol " + std::to_string(v));
          break;
        }
        case FRAME: u<uint64_t>(); break;
        case STOP: {
          check_tree(top(), 0);  // still on the stack: a failure tears it down iteratively
          // A cycle anywhere, even in a value that was popped, would never be freed (the destructor breaks cycles
          // only after a failure, when nothing built here is returned): every list and dict is checked.
          for (auto& v : made_) check_tree(v, 0);
          succeeded_ = true;
          return pop();
        }
        case MARK: marks_.push_back(stack_.size()); break;
        case POP: pop(); break;
        case POP_MARK: pop_mark(); break;
        case DUP: push(top()); break;
        case NONE: push(PyValue()); break;
        case NEWTRUE: push(PyValue::boolean(true)); break;
        case NEWFALSE: push(PyValue::boolean(false)); break;
        case BININT: push(PyValue::integer(int32_t(u<uint32_t>()))); break;
        case BININT1: push(PyValue::integer(u<uint8_t>())); break;
        case BININT2: push(PyValue::integer(u<uint16_t>())); break;
        case LONG1: {
          uint8_t n = u<uint8_t>();
          if (n > 8) fail("integer wider than 64 bits (" + std::to_string(n) + " bytes)");
          std::string_view d = take(n);
          uint64_t v = 0;
          for (size_t i = 0; i < n; ++i) v |= uint64_t(uint8_t(d[i])) << (8 * i);
          if (n > 0 && n < 8 && (uint8_t(d[n - 1]) & 0x80)) v |= ~uint64_t(0) << (8 * n);  // sign-extend
          push(PyValue::integer(int64_t(v)));
          break;
        }
        case BINFLOAT: {
          uint64_t bits = 0;
          std::string_view d = take(8);
          for (int i = 0; i < 8; ++i) bits = (bits << 8) | uint8_t(d[i]);  // big-endian
          push(PyValue::real(std::bit_cast<double>(bits)));
          break;
        }
        case BINUNICODE: push(PyValue::str(std::string(take(u<uint32_t>())))); break;
        case SHORT_BINUNICODE: push(PyValue::str(std::string(take(u<uint8_t>())))); break;
        case BINUNICODE8: push(PyValue::str(std::string(take(size_t(u<uint64_t>()))))); break;
        case BINSTRING: {
          int32_t n = int32_t(u<uint32_t>());
          if (n < 0) fail("negative string length");
          push(PyValue::str(std::string(take(size_t(n)))));
          break;
        }
        case SHORT_BINSTRING: push(PyValue::str(std::string(take(u<uint8_t>())))); break;
        case BINPUT: put(u<uint8_t>()); break;
        case LONG_BINPUT: put(u<uint32_t>()); break;
        case MEMOIZE: put(uint32_t(memo_.size())); break;
        case BINGET: get(u<uint8_t>()); break;
        case LONG_BINGET: get(u<uint32_t>()); break;
        case EMPTY_DICT: push(made(PyValue::dict())); break;
        case EMPTY_LIST: push(made(PyValue::list())); break;
        case EMPTY_TUPLE: push(PyValue::tuple()); break;
        case TUPLE: push(PyValue::tuple(pop_mark())); break;
        case TUPLE1:
        case TUPLE2:
        case TUPLE3: {
          size_t n = op - TUPLE1 + 1;
          if (stack_.size() < n + floor()) fail("stack underflow");
          std::vector<PyValue> items(stack_.end() - long(n), stack_.end());
          stack_.resize(stack_.size() - n);
          push(PyValue::tuple(std::move(items)));
          break;
        }
        case LIST: push(made(PyValue::list(pop_mark()))); break;
        case DICT: {
          PyValue d = made(PyValue::dict());
          set_items(d, pop_mark());
          push(d);
          break;
        }
        case APPEND: {
          PyValue v = pop();
          expect_list(top()).append(std::move(v));
          break;
        }
        case APPENDS: {
          auto items = pop_mark();
          PyValue& l = expect_list(top());
          for (auto& v : items) l.append(std::move(v));
          break;
        }
        case SETITEM: {
          PyValue v = pop(), k = pop();
          set_items(expect_dict(top()), {std::move(k), std::move(v)});
          break;
        }
        case SETITEMS: {
          auto items = pop_mark();
          set_items(expect_dict(top()), std::move(items));
          break;
        }
        case GLOBAL: {
          std::string module = line(), name = line();
          push(global(module, name));
          break;
        }
        case STACK_GLOBAL: {
          PyValue name = pop(), module = pop();
          if (!name.is_str() || !module.is_str()) fail("STACK_GLOBAL needs two strings");
          push(global(module.as_str(), name.as_str()));
          break;
        }
        case REDUCE: {
          PyValue args = pop(), fn = pop();
          push(made(call(fn, args)));
          break;
        }
        case NEWOBJ: {
          PyValue args = pop(), cls = pop();
          if (cls.kind() != PyValue::Kind::Global || cls.as_str() != "collections.OrderedDict")
            fail("NEWOBJ of unsupported class " + cls.repr());
          push(made(call(cls, args)));
          break;
        }
        case BUILD: {
          PyValue state = pop();
          top();
          bool empty = state.is_none() || ((state.is_dict() || state.is_sequence()) && state.size() == 0);
          if (!empty) fail("BUILD with a non-empty state on " + std::string(top().type_name()) + " is not supported");
          break;
        }
        case BINPERSID: push(persistent(pop())); break;
        default: fail_at(op_pos_, "unsupported pickle opcode " + hex_byte(op));
      }
    }
  }

 private:
  [[noreturn]] void fail_at(size_t at, const std::string& what) const {
    throw InputError(where_ + ": " + what + " at offset " + std::to_string(at));
  }
  [[noreturn]] void fail(const std::string& what) const {
    fail_at(op_pos_, what + " (opcode " + hex_byte(uint8_t(b_[op_pos_])) + ")");
  }
  std::string_view take(size_t n) {
    if (n > b_.size() - pos_) fail_at(op_pos_, "truncated pickle (needs " + std::to_string(n) + " more bytes)");
    auto s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  template <class T> T u() {
    std::string_view d = take(sizeof(T));
    T v = 0;
    for (size_t i = 0; i < sizeof(T); ++i) v |= T(uint8_t(d[i])) << (8 * i);
    return v;
  }
  std::string line() {
    size_t e = b_.find('\n', pos_);
    if (e == std::string_view::npos) fail_at(op_pos_, "truncated pickle (GLOBAL without newline)");
    std::string s(b_.substr(pos_, e - pos_));
    pos_ = e + 1;
    return s;
  }
  size_t floor() const { return marks_.empty() ? 0 : marks_.back(); }
  void push(PyValue v) { stack_.push_back(std::move(v)); }
  PyValue& top() {
    if (stack_.size() <= floor()) fail("stack underflow");
    return stack_.back();
  }
  PyValue pop() {
    PyValue v = std::move(top());
    stack_.pop_back();
    return v;
  }
  std::vector<PyValue> pop_mark() {
    if (marks_.empty()) fail("no MARK on the stack");
    size_t m = marks_.back();
    marks_.pop_back();
    std::vector<PyValue> items(std::make_move_iterator(stack_.begin() + long(m)), std::make_move_iterator(stack_.end()));
    stack_.resize(m);
    return items;
  }
  // Python numbers memo entries 0, 1, 2, ...: a dense vector, with a map for anything sparse.
  void put(uint32_t i) {
    if (i < memo_.size() + 4096) {
      if (i >= memo_.size()) {
        memo_.resize(i + 1);
        set_.resize(i + 1, false);
      }
      memo_[i] = top();
      set_[i] = true;
    } else {
      sparse_memo_[i] = top();
    }
  }
  void get(uint32_t i) {
    if (i < set_.size() && set_[i]) {
      push(memo_[i]);
      return;
    }
    auto it = sparse_memo_.find(i);
    if (it == sparse_memo_.end()) fail("memo key " + std::to_string(i) + " was never stored");
    push(it->second);
  }

  PyValue& expect_list(PyValue& v) {
    if (v.kind() != PyValue::Kind::List) fail(std::string("append to ") + v.type_name());
    return v;
  }
  PyValue& expect_dict(PyValue& v) {
    if (!v.is_dict()) fail(std::string("setitem on ") + v.type_name());
    return v;
  }
  void set_items(PyValue& d, std::vector<PyValue> kv) {
    if (kv.size() % 2) fail("odd number of items for a dict");
    try {
      for (size_t i = 0; i < kv.size(); i += 2) d.set(std::move(kv[i]), std::move(kv[i + 1]));
    } catch (const InputError& e) {
      fail(e.what());
    }
  }
  PyValue global(const std::string& module, const std::string& name) {
    std::string full = module + "." + name;
    bool ok = storage_type(full) != nullptr;
    for (auto* c : kCallables) ok = ok || full == c;
    if (!ok) fail("unsupported global '" + full + "'");
    return PyValue::global(module, name);
  }

  // ('storage', storage_type, key, location, numel) → a storage reference whose bytes exist.
  PyValue persistent(const PyValue& pid) {
    if (pid.kind() != PyValue::Kind::Tuple || pid.size() < 5 || !pid.items()[0].is_str() ||
        pid.items()[0].as_str() != "storage")
      fail("unsupported persistent id " + pid.repr());
    const auto& it = pid.items();
    const StorageType* st = it[1].kind() == PyValue::Kind::Global ? storage_type(it[1].as_str()) : nullptr;
    if (!st) fail("persistent id with unsupported storage type " + it[1].repr());
    if (!it[2].is_str() || it[4].kind() != PyValue::Kind::Int) fail("malformed persistent id " + pid.repr());
    const std::string& key = it[2].as_str();
    int64_t numel = it[4].as_int();
    const std::string& bytes = load_(key);
    size_t es = dtype_size(st->dtype);
    if (numel < 0 || uint64_t(numel) > bytes.size() / es || uint64_t(numel) * es != bytes.size())
      fail("storage '" + key + "' has " + std::to_string(bytes.size()) + " bytes, expected " + std::to_string(numel) +
           " x " + std::to_string(es));
    return PyValue::storage(key, st->dtype, numel);
  }

  std::vector<int64_t> int_tuple(const PyValue& v, const char* what) {
    if (!v.is_sequence()) fail(std::string("tensor ") + what + " must be a tuple, got " + v.type_name());
    std::vector<int64_t> out;
    for (auto& e : v.items()) {
      if (e.kind() != PyValue::Kind::Int) fail(std::string("tensor ") + what + " holds a " + e.type_name());
      out.push_back(e.as_int());
    }
    return out;
  }

  PyValue rebuild_tensor(const std::vector<PyValue>& a) {
    if (a[0].kind() != PyValue::Kind::Storage) fail("tensor rebuilt from a " + std::string(a[0].type_name()) + ", not a storage");
    if (a[1].kind() != PyValue::Kind::Int) fail("tensor storage offset is not an int");
    Tensor t;
    t.dtype = a[0].storage_dtype();
    t.storage_key = a[0].as_str();
    t.storage_offset = a[1].as_int();
    t.shape = int_tuple(a[2], "size");
    t.strides = int_tuple(a[3], "stride");
    if (t.shape.size() != t.strides.size()) fail("tensor size and stride have different lengths");
    int64_t numel = a[0].storage_numel();
    // Bounds: every element offset + Σ (size_i - 1) * stride_i must lie inside the storage.
    int64_t last = t.storage_offset, count = 1;
    for (size_t i = 0; i < t.shape.size(); ++i) {
      if (t.shape[i] < 0 || t.strides[i] < 0) fail("negative tensor size or stride");
      if (t.shape[i] == 0) count = 0;
      else if (count > 0 && t.shape[i] > (int64_t(1) << 40) / count) fail("tensor size out of range");
      else count *= t.shape[i];
    }
    // Zero strides let a view be larger than its storage; cap that so a hostile file cannot ask for terabytes.
    if (count > numel * 16 + 1024) fail("tensor view of " + std::to_string(count) + " elements over a storage of " + std::to_string(numel));
    if (t.storage_offset < 0) fail("negative storage offset");
    if (t.storage_offset > numel) fail("storage offset " + std::to_string(t.storage_offset) + " past its storage of " + std::to_string(numel) + " elements");
    if (count > 0) {
      for (size_t i = 0; i < t.shape.size(); ++i) {
        if (t.strides[i] > numel) fail("tensor stride out of range");
        int64_t span = 0;  // checked: a hostile size x stride must not wrap around
        if (__builtin_mul_overflow(t.shape[i] - 1, t.strides[i], &span) || __builtin_add_overflow(last, span, &last))
          fail("tensor view out of range");
      }
      if (last >= numel)
        fail("tensor view (offset " + std::to_string(t.storage_offset) + ", size " + t.shape_str() +
             ") reaches past its storage '" + t.storage_key + "' of " + std::to_string(numel) + " elements");
    }
    const std::string& src = load_(t.storage_key);
    size_t es = dtype_size(t.dtype);
    if (count > 0 && size_t(last + 1) > src.size() / es)
      fail("storage '" + t.storage_key + "' holds " + std::to_string(src.size() / es) + " elements, the view reaches element " +
           std::to_string(last));
    t.bytes.resize(size_t(count) * es);
    // Odometer over the view: copies element by element, contiguous runs by memcpy.
    size_t nd = t.shape.size();
    bool contiguous = true;
    for (int64_t i = int64_t(nd) - 1, expect = 1; i >= 0; --i) {
      if (t.shape[size_t(i)] != 1 && t.strides[size_t(i)] != expect) contiguous = false;
      expect *= t.shape[size_t(i)];
    }
    if (count > 0 && contiguous) {
      std::memcpy(t.bytes.data(), src.data() + size_t(t.storage_offset) * es, t.bytes.size());
    } else if (count > 0) {
      std::vector<int64_t> idx(nd, 0);
      for (int64_t k = 0; k < count; ++k) {
        int64_t off = t.storage_offset;
        for (size_t i = 0; i < nd; ++i) off += idx[i] * t.strides[i];
        std::memcpy(t.bytes.data() + size_t(k) * es, src.data() + size_t(off) * es, es);
        for (size_t i = nd; i-- > 0;) {
          if (++idx[i] < t.shape[i]) break;
          idx[i] = 0;
        }
      }
    }
    if (big_ && es > 1)
      for (size_t k = 0; k < size_t(count); ++k) std::reverse(t.bytes.begin() + long(k * es), t.bytes.begin() + long((k + 1) * es));
    if (t.dtype == DType::Bool)
      for (auto& byte : t.bytes) byte = std::byte(byte != std::byte(0));
    return PyValue::tensor(std::move(t));
  }

  PyValue call(const PyValue& fn, const PyValue& args) {
    if (fn.kind() != PyValue::Kind::Global) fail(std::string("call of a ") + fn.type_name() + ", not a global");
    if (args.kind() != PyValue::Kind::Tuple) fail("call arguments are not a tuple");
    const std::string& name = fn.as_str();
    const auto& a = args.items();
    if (name == "torch._utils._rebuild_tensor_v2" || name == "torch._utils._rebuild_tensor") {
      if (a.size() < 4) fail(name + " needs at least 4 arguments, got " + std::to_string(a.size()));
      return rebuild_tensor(a);
    }
    if (name == "torch._utils._rebuild_parameter" || name == "torch._utils._rebuild_parameter_with_state") {
      if (a.empty() || !a[0].is_tensor()) fail(name + " of a non-tensor");
      return a[0];
    }
    if (name == "collections.OrderedDict") {
      PyValue d = PyValue::dict();
      if (a.size() == 1 && a[0].is_sequence()) {
        for (auto& kv : a[0].items()) {
          if (kv.kind() != PyValue::Kind::Tuple || kv.size() != 2) fail("OrderedDict items must be pairs");
          set_items(d, {kv.items()[0], kv.items()[1]});
        }
      } else if (!a.empty()) {
        fail("OrderedDict with unsupported arguments");
      }
      return d;
    }
    fail("call of unsupported global '" + name + "'");
  }

  // Rejects structures that refer to themselves or nest deeper than kMaxDepth (printing or writing them
  // would not end). Heights of checked containers are memoised, so shared sub-trees cost one visit.
  static constexpr int kMaxDepth = 512;
  // Records a list or dict (whatever `v` is, it is passed on) so that the destructor can break the cycles it closes.
  PyValue made(PyValue v) {
    if (v.is_dict() || v.kind() == PyValue::Kind::List) made_.push_back(v);
    return v;
  }

  int check_tree(const PyValue& v, int depth) {
    if (depth > kMaxDepth) fail_at(pos_, "value nests deeper than " + std::to_string(kMaxDepth) + " levels");
    const void* id = nullptr;
    if (v.is_sequence()) id = &v.items();
    else if (v.is_dict()) id = &v.as_dict();
    else return 0;
    if (auto it = height_.find(id); it != height_.end()) {
      if (depth + it->second > kMaxDepth) fail_at(pos_, "value nests deeper than " + std::to_string(kMaxDepth) + " levels");
      return it->second;
    }
    if (!on_path_.insert(id).second) fail_at(pos_, "value contains itself (recursive structure)");
    int h = 0;
    if (v.is_sequence())
      for (auto& e : v.items()) h = std::max(h, check_tree(e, depth + 1));
    else
      for (auto& [k, e] : v.as_dict().items) h = std::max(h, check_tree(e, depth + 1));
    on_path_.erase(id);
    height_[id] = h + 1;
    return h + 1;
  }

 public:
  // Tears down whatever is left without recursion, so a hostile, absurdly deep structure cannot overflow the stack
  // while it is freed. After a failure nothing built here survives, so shared containers are emptied too: that
  // breaks reference cycles (DUP or a memo reference can put a list inside itself), which would otherwise leak.
  ~Unpickler() {
    std::vector<PyValue> work;
    for (auto& v : made_) work.push_back(std::move(v));
    made_.clear();
    for (auto& v : stack_) work.push_back(std::move(v));
    for (auto& v : memo_) work.push_back(std::move(v));
    for (auto& [k, v] : sparse_memo_) work.push_back(std::move(v));
    stack_.clear();
    memo_.clear();
    sparse_memo_.clear();
    while (!work.empty()) {
      PyValue v = std::move(work.back());
      work.pop_back();
      v.release_children(work, !succeeded_);
    }
  }

 private:
  std::string_view b_;
  const std::string& where_;
  const StorageLoader& load_;
  bool big_;
  size_t pos_ = 0, op_pos_ = 0;
  bool succeeded_ = false;  // STOP reached and no cycle anywhere: the result (sharing containers with memo_) is returned
  std::vector<PyValue> made_;  // every list and dict built: only they can close a cycle (tuples are immutable)
  std::vector<PyValue> stack_;
  std::vector<size_t> marks_;
  std::vector<PyValue> memo_;
  std::vector<bool> set_;
  std::unordered_map<uint64_t, PyValue> sparse_memo_;
  std::unordered_set<const void*> on_path_;
  std::unordered_map<const void*, int> height_;
};

const char* storage_name(DType d) {
  switch (d) {
    case DType::Float32: return "FloatStorage";
    case DType::Float64: return "DoubleStorage";
    case DType::Int64: return "LongStorage";
    case DType::Int32: return "IntStorage";
    case DType::Int16: return "ShortStorage";
    case DType::Int8: return "CharStorage";
    case DType::UInt8: return "ByteStorage";
    case DType::Bool: return "BoolStorage";
  }
  return "FloatStorage";
}

class Pickler {
 public:
  explicit Pickler(std::vector<std::string>& storages) : storages_(storages) {}
  std::string run(const PyValue& v) {
    out_.push_back(char(PROTO));
    out_.push_back(2);
    write(v, 0);
    out_.push_back(STOP);
    return std::move(out_);
  }

 private:
  template <class T> void le(T v) {
    for (size_t i = 0; i < sizeof(T); ++i) out_.push_back(char((uint64_t(v) >> (8 * i)) & 0xff));
  }
  void op(uint8_t o) { out_.push_back(char(o)); }
  void put_memo() {
    if (memo_ < 256) {
      op(BINPUT);
      le<uint8_t>(uint8_t(memo_));
    } else {
      op(LONG_BINPUT);
      le<uint32_t>(memo_);
    }
    ++memo_;
  }
  bool get_memo(std::unordered_map<std::string, uint32_t>& m, const std::string& key) {
    auto it = m.find(key);
    if (it == m.end()) {
      m[key] = memo_;
      return false;
    }
    if (it->second < 256) {
      op(BINGET);
      le<uint8_t>(uint8_t(it->second));
    } else {
      op(LONG_BINGET);
      le<uint32_t>(it->second);
    }
    return true;
  }
  void write_int(int64_t i) {
    if (i >= 0 && i < 256) {
      op(BININT1);
      le<uint8_t>(uint8_t(i));
    } else if (i >= 0 && i < 65536) {
      op(BININT2);
      le<uint16_t>(uint16_t(i));
    } else if (i >= INT32_MIN && i <= INT32_MAX) {
      op(BININT);
      le<uint32_t>(uint32_t(int32_t(i)));
    } else {
      // Python's encode_long: minimal little-endian two's complement.
      uint8_t bytes[8];
      for (int k = 0; k < 8; ++k) bytes[k] = uint8_t(uint64_t(i) >> (8 * k));
      int n = 8;
      while (n > 1 && ((bytes[n - 1] == 0 && !(bytes[n - 2] & 0x80)) || (bytes[n - 1] == 0xff && (bytes[n - 2] & 0x80)))) --n;
      op(LONG1);
      le<uint8_t>(uint8_t(n));
      out_.append(reinterpret_cast<const char*>(bytes), size_t(n));
    }
  }
  void write_str(const std::string& s) {
    if (get_memo(strs_, s)) return;
    if (s.size() > UINT32_MAX) throw std::invalid_argument("pickle: string longer than 4 GiB");
    op(BINUNICODE);
    le<uint32_t>(uint32_t(s.size()));
    out_.append(s);
    put_memo();
  }
  void write_global(const std::string& module, const std::string& name) {
    if (get_memo(globals_, module + "." + name)) return;
    op(GLOBAL);
    out_ += module + "\n" + name + "\n";
    put_memo();
  }
  void write_tuple_ints(const std::vector<int64_t>& v) {
    if (v.empty()) {
      op(EMPTY_TUPLE);
    } else if (v.size() <= 3) {
      for (auto x : v) write_int(x);
      op(uint8_t(TUPLE1 + v.size() - 1));
    } else {
      op(MARK);
      for (auto x : v) write_int(x);
      op(TUPLE);
    }
    put_memo();
  }
  void write_tensor(const Tensor& t) {
    std::string key = std::to_string(storages_.size());
    storages_.emplace_back(reinterpret_cast<const char*>(t.bytes.data()), t.bytes.size());
    std::vector<int64_t> stride(t.shape.size());
    for (int64_t i = int64_t(t.shape.size()) - 1, s = 1; i >= 0; --i) {
      stride[size_t(i)] = s;
      s *= t.shape[size_t(i)];
    }
    write_global("torch._utils", "_rebuild_tensor_v2");
    op(MARK);
    op(MARK);
    write_str("storage");
    write_global("torch", storage_name(t.dtype));
    write_str(key);
    write_str("cpu");
    write_int(t.numel());
    op(TUPLE);
    put_memo();
    op(BINPERSID);
    write_int(0);
    write_tuple_ints(t.shape);
    write_tuple_ints(stride);
    op(NEWFALSE);
    write_global("collections", "OrderedDict");
    op(EMPTY_TUPLE);
    op(REDUCE);
    put_memo();
    op(TUPLE);
    put_memo();
    op(REDUCE);
    put_memo();
  }
  void write(const PyValue& v, int depth) {
    if (depth > 512) throw std::invalid_argument("pickle: value nests deeper than 512 levels");
    switch (v.kind()) {
      case PyValue::Kind::None: op(NONE); break;
      case PyValue::Kind::Bool: op(v.as_bool() ? NEWTRUE : NEWFALSE); break;
      case PyValue::Kind::Int: write_int(v.as_int()); break;
      case PyValue::Kind::Float: {
        op(BINFLOAT);
        uint64_t bits = std::bit_cast<uint64_t>(v.as_float());
        for (int i = 7; i >= 0; --i) out_.push_back(char((bits >> (8 * i)) & 0xff));
        break;
      }
      case PyValue::Kind::Str: write_str(v.as_str()); break;
      case PyValue::Kind::Tuple: {
        const auto& it = v.items();
        if (it.empty()) {
          op(EMPTY_TUPLE);
          break;
        }
        if (it.size() > 3) op(MARK);
        for (auto& e : it) write(e, depth + 1);
        op(it.size() <= 3 ? uint8_t(TUPLE1 + it.size() - 1) : uint8_t(TUPLE));
        put_memo();
        break;
      }
      case PyValue::Kind::List: {
        op(EMPTY_LIST);
        put_memo();
        const auto& it = v.items();
        for (size_t i = 0; i < it.size(); i += 1000) {  // Python batches APPENDS by 1000
          size_t n = std::min<size_t>(1000, it.size() - i);
          if (n == 1) {
            write(it[i], depth + 1);
            op(APPEND);
            continue;
          }
          op(MARK);
          for (size_t k = i; k < i + n; ++k) write(it[k], depth + 1);
          op(APPENDS);
        }
        break;
      }
      case PyValue::Kind::Dict: {
        op(EMPTY_DICT);
        put_memo();
        const auto& it = v.as_dict().items;
        for (size_t i = 0; i < it.size(); i += 1000) {
          size_t n = std::min<size_t>(1000, it.size() - i);
          if (n > 1) op(MARK);
          for (size_t k = i; k < i + n; ++k) {
            write(it[k].first, depth + 1);
            write(it[k].second, depth + 1);
          }
          op(n > 1 ? SETITEMS : SETITEM);
        }
        break;
      }
      case PyValue::Kind::Tensor: write_tensor(v.as_tensor()); break;
      case PyValue::Kind::Global: {
        const std::string& s = v.as_str();
        size_t dot = s.rfind('.');
        write_global(s.substr(0, dot), s.substr(dot + 1));
        break;
      }
      case PyValue::Kind::Storage: throw std::invalid_argument("pickle: a bare storage cannot be written");
    }
  }

  std::vector<std::string>& storages_;
  std::string out_;
  uint32_t memo_ = 0;
  std::unordered_map<std::string, uint32_t> strs_, globals_;
};

}  // namespace

PyValue unpickle(std::string_view bytes, const std::string& where, const StorageLoader& load_storage, bool big_endian) {
  return Unpickler(bytes, where, load_storage, big_endian).run();
}

std::string pickle(const PyValue& v, std::vector<std::string>& storages) { return Pickler(storages).run(v); }

}  // namespace funco::pt
