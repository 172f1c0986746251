// .pt container: zip layer, pickle layer, real PyTorch files, corrupted inputs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "datasets/torch/pickle.hpp"
#include "datasets/torch/pt.hpp"
#include "datasets/torch/zip.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "tests/data/pickle_asm.hpp"
#include "tests/support/support.hpp"

namespace fs = std::filesystem;
using namespace funco;
using namespace funco::pt;
using ::testing::HasSubstr;

using namespace funco::test;
namespace {

// Deep equality of value trees (floats bitwise, so NaN round-trips are checked too).
void expect_same(const PyValue& a, const PyValue& b, const std::string& path = "root") {
  ASSERT_EQ(a.kind(), b.kind()) << path;
  using K = PyValue::Kind;
  switch (a.kind()) {
    case K::None: break;
    case K::Bool: EXPECT_EQ(a.as_bool(), b.as_bool()) << path; break;
    case K::Int: EXPECT_EQ(a.as_int(), b.as_int()) << path; break;
    case K::Float: EXPECT_EQ(std::bit_cast<uint64_t>(a.as_float()), std::bit_cast<uint64_t>(b.as_float())) << path; break;
    case K::Str:
    case K::Global: EXPECT_EQ(a.as_str(), b.as_str()) << path; break;
    case K::List:
    case K::Tuple:
      ASSERT_EQ(a.size(), b.size()) << path;
      for (size_t i = 0; i < a.size(); ++i) expect_same(a.items()[i], b.items()[i], path + "[" + std::to_string(i) + "]");
      break;
    case K::Dict:
      ASSERT_EQ(a.size(), b.size()) << path;
      for (size_t i = 0; i < a.size(); ++i) {
        expect_same(a.as_dict().items[i].first, b.as_dict().items[i].first, path + ".key");
        expect_same(a.as_dict().items[i].second, b.as_dict().items[i].second, path + "." + a.as_dict().items[i].first.repr());
      }
      break;
    case K::Tensor:
      EXPECT_EQ(a.as_tensor().dtype, b.as_tensor().dtype) << path;
      EXPECT_EQ(a.as_tensor().shape, b.as_tensor().shape) << path;
      EXPECT_TRUE(a.as_tensor().bytes == b.as_tensor().bytes) << path;
      break;
    case K::Storage: ADD_FAILURE() << "storage in a loaded tree at " << path; break;
  }
}

}  // namespace

TEST(Zip, RoundTripStoredDeflateAlignedAndZip64) {
  for (bool z64 : {false, true}) {
    zip::Writer w(z64);
    std::string big(100000, 'a');
    for (size_t i = 0; i < big.size(); ++i) big[i] = char('a' + (i * 7919) % 13);
    w.add("a/data.pkl", "hello");
    w.add("a/data/0", big);
    w.add("a/data/1", big, /*deflate=*/true);
    w.add("a/empty", "");
    std::string bytes = w.finish();
    zip::Reader r(bytes, "mem.zip");
    ASSERT_EQ(r.entries().size(), 4u);
    EXPECT_EQ(r.read("a/data.pkl"), "hello");
    EXPECT_EQ(r.read("a/data/0"), big);
    EXPECT_EQ(r.read("a/data/1"), big);
    EXPECT_EQ(r.read("a/empty"), "");
    EXPECT_EQ(r.find("a/data/1")->method, 8);
    EXPECT_LT(r.find("a/data/1")->compressed_size, big.size() / 2);
    // Stored data start on a 64-byte boundary (PyTorch's mmap layout): header 30 + name + extra.
    for (auto& e : r.entries()) {
      uint16_t n, x;
      std::memcpy(&n, bytes.data() + e.local_header_offset + 26, 2);
      std::memcpy(&x, bytes.data() + e.local_header_offset + 28, 2);
      EXPECT_EQ((e.local_header_offset + 30 + n + x) % 64, 0u) << e.name;
    }
    expect_input_error([&] { r.read("a/missing"); }, {"mem.zip", "no entry 'a/missing'"});
  }
}

TEST(Zip, CorruptionIsInputError) {
  zip::Writer w;
  w.add("a/x", std::string(300, 'x'));
  w.add("a/y", std::string(3000, 'y'), true);
  std::string good = w.finish();
  // Every truncation fails cleanly, either opening the archive or reading an entry.
  for (size_t n = 0; n < good.size(); n += 7) {
    std::string cut = good.substr(0, n);
    EXPECT_THROW(
        {
          zip::Reader r(cut, "cut.zip");
          r.read("a/x");
          r.read("a/y");
        },
        InputError)
        << n;
  }
  zip::Reader ok(good, "good.zip");
  // Flip a byte of the stored CRC in the central directory → CRC mismatch on read.
  std::string bad = good;
  size_t cd = good.find("PK\x01\x02");
  bad[cd + 16] ^= 0x5a;
  expect_input_error([&] { zip::Reader(bad, "crc.zip").read("a/x"); }, {"crc.zip", "a/x", "CRC-32"});
  // Flip a data byte of each entry.
  for (const char* name : {"a/x", "a/y"}) {
    bad = good;
    const zip::Entry* e = ok.find(name);
    uint16_t n, x;
    std::memcpy(&n, good.data() + e->local_header_offset + 26, 2);
    std::memcpy(&x, good.data() + e->local_header_offset + 28, 2);
    bad[e->local_header_offset + 30 + n + x + 5] ^= 0x01;
    EXPECT_THROW(zip::Reader(bad, "flip.zip").read(name), InputError) << name;
  }
  expect_input_error([] { zip::Reader(std::string(100, 'q'), "junk.bin"); }, {"junk.bin", "not a zip"});
}

// A deflated entry whose declared size is edited up to just under deflate's 1032:1 (1 MB claiming ~1 GB) is not
// allocated: the output grows with what the stream yields (it used to be allocated whole: std::bad_alloc under
// this limit), and the stream's end refuses the claim.
TEST(Zip, InflatedEntrySizeIsNotAllocated) {
  std::string noise(size_t(1) << 20, '\0');
  std::mt19937 rng(5);
  for (auto& c : noise) c = char(rng());
  zip::Writer w;
  w.add("a/data/0", noise, /*deflate=*/true);
  std::string bytes = w.finish();
  const size_t cd = bytes.rfind("PK\x01\x02");
  ASSERT_NE(cd, std::string::npos);
  uint32_t packed = 0;
  std::memcpy(&packed, bytes.data() + cd + 20, 4);
  const uint32_t claim = packed * 1000u;
  ASSERT_GT(claim, uint32_t(1) << 29);
  std::memcpy(bytes.data() + cd + 24, &claim, 4);
  zip::Reader r(bytes, "big.zip");
  AddressSpaceLimit limit(size_t(256) << 20);
  expect_input_error([&] { r.read("a/data/0"); }, {"big.zip", "a/data/0", "shorter than its declared size"});
}

TEST(Pickle, RoundTripEveryKind) {
  PyValue root = PyValue::dict();
  for (int64_t i : std::vector<int64_t>{0, 1, 255, 256, 65535, 65536, -1, -256, INT32_MIN, INT32_MAX,
                                        int64_t(INT32_MAX) + 1, int64_t(1) << 40, -(int64_t(1) << 40),
                                        std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::max()})
    root.set(PyValue::str("int " + std::to_string(i)), PyValue::integer(i));
  for (double f : {0.0, -0.0, 1.5, -1e300, 1e-310, std::numeric_limits<double>::infinity(), std::nan("")})
    root.set(PyValue::real(f), PyValue::real(f));  // float keys as well as values
  root.set(PyValue::str("none"), PyValue());
  root.set(PyValue::str("t"), PyValue::boolean(true));
  root.set(PyValue::str("f"), PyValue::boolean(false));
  root.set(PyValue::str("unicode"), PyValue::str("Zürich ✓"));
  PyValue big = PyValue::list();
  for (int i = 0; i < 2500; ++i) big.append(PyValue::str(i % 2 ? "odd" : "even"));  // memoised strings, APPENDS batches
  root.set(PyValue::str("big list"), big);
  for (int n = 0; n <= 5; ++n) {
    std::vector<PyValue> items;
    for (int i = 0; i < n; ++i) items.push_back(PyValue::integer(i));
    root.set(PyValue::integer(100 + n), PyValue::tuple(items));
  }
  PyValue nested = PyValue::dict();
  nested.set(PyValue::str("inner"), PyValue::list({PyValue::tuple({PyValue::str("a"), PyValue::real(2.5)})}));
  root.set(PyValue::str("nested"), nested);
  root.set(PyValue::str("f32"), PyValue::tensor(Tensor::from<float>({2, 3}, std::vector<float>{1, 2, 3, 4, 5, 6})));
  root.set(PyValue::str("f64"), PyValue::tensor(Tensor::from<double>({4}, std::vector<double>{-1, 0.5, 1e-300, 7})));
  root.set(PyValue::str("i64"), PyValue::tensor(Tensor::from<int64_t>({1, 2}, std::vector<int64_t>{-5, int64_t(1) << 50})));
  root.set(PyValue::str("i32"), PyValue::tensor(Tensor::from<int32_t>({2}, std::vector<int32_t>{-7, 9})));
  root.set(PyValue::str("u8"), PyValue::tensor(Tensor::from<uint8_t>({3}, std::vector<uint8_t>{0, 128, 255})));
  root.set(PyValue::str("b"), PyValue::tensor(Tensor::from<bool>({2, 2}, std::vector<bool>{true, false, false, true})));
  root.set(PyValue::str("scalar"), PyValue::tensor(Tensor::from<float>({}, std::vector<float>{3.25f})));
  root.set(PyValue::str("empty"), PyValue::tensor(Tensor::from<float>({0, 3}, std::vector<float>{})));
  // A big dict crosses the 1000-item SETITEMS batch and the 256-entry memo (LONG_BINPUT/LONG_BINGET).
  PyValue many = PyValue::dict();
  for (int i = 0; i < 1500; ++i) many.set(PyValue::str("k" + std::to_string(i)), PyValue::str("v" + std::to_string(i % 300)));
  root.set(PyValue::str("many"), many);

  fs::path dir = make_temp_dir("pt");
  save(dir / "round.pt", root);
  PyValue back = load(dir / "round.pt");
  expect_same(root, back);
  // Writing what we read gives the same bytes: the writer is deterministic.
  save(dir / "again.pt", back, {.archive = "round"});
  EXPECT_EQ(read_file(dir / "round.pt"), read_file(dir / "again.pt"));
  // The archive folder is the file's stem, as torch.save names it; zip64 variant reads back too.
  zip::Reader z(read_file(dir / "round.pt"), "round.pt");
  EXPECT_NE(z.find("round/data.pkl"), nullptr);
  EXPECT_NE(z.find("round/version"), nullptr);
  expect_same(root, load_bytes(save_bytes(root, {.archive = "x", .force_zip64 = true}), "z64"));
  // Tensor accessors.
  PyCursor c(back, "round.pt");
  auto f = c["f32"].tensor({2, 3}).data<float>();
  EXPECT_EQ(f[4], 5.0f);
  EXPECT_EQ(c["f64"].tensor().to_vector()(3), 7.0);
  EXPECT_EQ(c["i64"].tensor().to_matrix()(0, 1), double(int64_t(1) << 50));
}

// Layout torch.save writes for a list of rows q[i] of one 2-D tensor: one storage, views with offsets,
// plus a transposed (non-contiguous) view. Assembled by hand, so the reader is checked independently.
TEST(Pickle, SharedStorageViewsAndStrides) {
  std::vector<float> q = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};  // 3 × 4
  Asm a;
  a.op(']').op('(');
  for (uint8_t row = 0; row < 3; ++row) a.tensor("FloatStorage", "0", 12, uint8_t(row * 4), {4}, {1});
  a.tensor("FloatStorage", "0", 12, 0, {4, 3}, {1, 4});  // q.T
  a.tensor("FloatStorage", "0", 12, 2, {3}, {4});        // q[:, 2]
  a.op('e');
  PyValue v = load_bytes(archive(a.done(), {{"0", raw(q)}}), "views.pt");
  PyCursor c(v, "views.pt");
  ASSERT_EQ(c.size(), 5u);
  for (size_t row = 0; row < 3; ++row) {
    auto t = c[row].tensor({4}).data<float>();
    for (size_t j = 0; j < 4; ++j) EXPECT_EQ(t[j], float(row * 4 + j));
    EXPECT_EQ(c[row].tensor().storage_offset, int64_t(row * 4));
  }
  auto tt = c[3].tensor({4, 3}).data<float>();
  for (size_t i = 0; i < 4; ++i)
    for (size_t j = 0; j < 3; ++j) EXPECT_EQ(tt[i * 3 + j], q[j * 4 + i]);
  auto col = c[4].tensor({3}).data<float>();
  EXPECT_EQ(col[0], 2.0f);
  EXPECT_EQ(col[2], 10.0f);
}

TEST(Pickle, MalformedInputsNameTheProblem) {
  std::vector<float> four = {1, 2, 3, 4};
  auto load_pkl = [&](const std::string& pkl) { return load_bytes(archive(pkl, {{"0", raw(four)}}), "bad.pt"); };
  expect_input_error([&] { load_pkl(Asm().op(0xff).done()); }, {"bad.pt", "data.pkl", "opcode 0xff", "offset 2"});
  expect_input_error([&] { load_pkl(Asm().global("os", "system").done()); }, {"unsupported global 'os.system'", "offset 2"});
  expect_input_error([&] { load_pkl(Asm().op(']').b); }, {"truncated pickle"});
  expect_input_error([&] { load_pkl(Asm().op('h').u8(7).done()); }, {"memo key 7"});
  expect_input_error([&] { load_pkl(Asm().op('a').done()); }, {"stack underflow"});
  expect_input_error([&] { load_pkl(Asm().op(']').op('q').u8(0).op('h').u8(0).op('a').done()); }, {"recursive"});
  // Storage of 4 floats claimed as 5; view past the end; missing storage record.
  expect_input_error([&] { load_pkl(Asm().tensor("FloatStorage", "0", 5, 0, {5}, {1}).done()); }, {"storage '0' has 16 bytes"});
  expect_input_error([&] { load_pkl(Asm().tensor("FloatStorage", "0", 4, 2, {3}, {1}).done()); }, {"reaches past its storage"});
  // An offset near 2^63 used to wrap the bounds check around (a segfault with a byte storage).
  for (int64_t offset : {INT64_MAX - 1, INT64_MAX / 4 + 3})
    expect_input_error([&] { load_pkl(Asm().tensor("FloatStorage", "0", 4, offset, {3}, {1}).done()); }, {"past its storage"});
  expect_input_error([&] { load_pkl(Asm().tensor("FloatStorage", "9", 4, 0, {4}, {1}).done()); }, {"missing storage record 'archive/data/9'"});
  expect_input_error([&] { load_pkl(Asm().tensor("HalfStorage", "0", 4, 0, {4}, {1}).done()); }, {"torch.HalfStorage"});
  // Not an archive / no data.pkl.
  zip::Writer w;
  w.add("x/other", "1");
  expect_input_error([&] { load_bytes(w.finish(), "nopkl.pt"); }, {"nopkl.pt", "data.pkl"});
}

TEST(Pickle, CursorErrorsNameFileAndPath) {
  PyValue root = PyValue::dict();
  PyValue meta = PyValue::list();
  for (int i = 0; i < 4; ++i)
    meta.append(PyValue::tuple({i == 3 ? PyValue::str("oops") : PyValue::tensor(Tensor::from<float>({1}, std::vector<float>{1})),
                                PyValue::str("obj"), PyValue::str("robot")}));
  root.set(PyValue::str("metadata"), meta);
  PyCursor c(root, "cmap_dataset.pt");
  EXPECT_NO_THROW(c["metadata"][0][0].tensor());
  expect_input_error([&] { c["metadata"][3][0].tensor(); }, {"cmap_dataset.pt: metadata[3][0]: expected tensor, got str"});
  expect_input_error([&] { c["metadata"][9]; }, {"cmap_dataset.pt: metadata: index 9 out of range (length 4)"});
  expect_input_error([&] { c["info"]; }, {"cmap_dataset.pt: missing key 'info' (keys: 'metadata')"});
  expect_input_error([&] { c["metadata"][0][0].tensor({3}); }, {"metadata[0][0]: expected tensor of shape [3], got [1]"});
  expect_input_error([&] { c["metadata"][0][1].integer(); }, {"metadata[0][1]: expected int, got str"});
}

// The real PyTorch files shipped with the data: dict link name → float32 N×3 point cloud.
TEST(RealPt, RobotPointCloudsLoad) {
  FUNCO_REQUIRE_DATA();
  fs::path dir = test::data_dir() / "PointCloud" / "robot";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " not present";
  size_t files = 0;
  for (auto& ent : fs::directory_iterator(dir)) {
    if (ent.path().extension() != ".pt") continue;
    ++files;
    PyValue v = load(ent.path());
    PyCursor c(v, ent.path().filename().string());
    ASSERT_TRUE(v.is_dict()) << ent.path();
    auto keys = c.keys();
    EXPECT_GE(keys.size(), 3u) << ent.path();
    size_t points = 0;
    for (size_t i = 0; i < keys.size(); ++i) {
      const Tensor& t = c.dict_value(i).tensor({-1, 3});
      ASSERT_EQ(t.dtype, DType::Float32) << keys[i];
      points += size_t(t.shape[0]);
      for (float x : t.data<float>()) {
        ASSERT_TRUE(std::isfinite(x)) << keys[i];
        EXPECT_LT(std::fabs(x), 0.5f) << keys[i];  // metres, link frames: a hand is smaller than that
      }
    }
    EXPECT_GT(points, 100u) << ent.path();
    // Rewrite with our writer and read back: identical tree.
    expect_same(v, load_bytes(save_bytes(v), "rewritten"));
  }
  EXPECT_GE(files, 1u);
  // Facts read off this file with pickletools: first key 'cylinder_link' is a 236 × 3 view of storage 0.
  fs::path allegro = dir / "allegro_hand.pt";
  if (fs::exists(allegro)) {
    PyValue v = load(allegro);
    PyCursor c(v, "allegro_hand.pt");
    EXPECT_EQ(c.keys().front(), "cylinder_link");
    EXPECT_EQ(c["cylinder_link"].tensor({236, 3}).storage_key, "0");
    EXPECT_EQ(c["base_link"].tensor({354, 3}).storage_key, "1");
    EXPECT_EQ(c.size(), 22u);
  }
}

// Archives other writers produce: DEFLATE-compressed records, big-endian storages.
TEST(Pickle, DeflatedRecordsAndBigEndianStorages) {
  std::vector<double> v = {1.5, -2.25, 1e10};
  std::string pkl = Asm().tensor("DoubleStorage", "0", 3, 0, {3}, {1}).done();
  zip::Writer w;
  w.add("arc/data.pkl", pkl, true);
  w.add("arc/data/0", raw(v), true);
  w.add("arc/version", "3\n", true);
  PyValue a = load_bytes(w.finish(), "deflated.pt");
  EXPECT_EQ(a.as_tensor().data<double>()[2], 1e10);

  std::string be = raw(v);
  for (size_t k = 0; k < 3; ++k) std::reverse(be.begin() + long(8 * k), be.begin() + long(8 * k + 8));
  zip::Writer w2;
  w2.add("arc/data.pkl", pkl);
  w2.add("arc/byteorder", "big");
  w2.add("arc/data/0", be);
  PyValue b = load_bytes(w2.finish(), "big.pt");
  auto d = b.as_tensor().data<double>();
  EXPECT_EQ(d[0], 1.5);
  EXPECT_EQ(d[1], -2.25);
  expect_input_error([] { PyValue::str("x").as_tensor().data<float>(); }, {"expected tensor, got str"});
  expect_input_error([&] { b.as_tensor().data<float>("big.pt: x"); }, {"big.pt: x: expected a float32 tensor, got float64 [3]"});
}

// The structure summary `funco pt` prints.
TEST(Pickle, DescribeShowsTypesShapesAndTruncates) {
  PyValue root = PyValue::dict();
  root.set(PyValue::str("points"), PyValue::tensor(Tensor::from<float>({2, 3}, std::vector<float>(6, 0.f))));
  PyValue l = PyValue::list();
  for (int i = 0; i < 5; ++i) l.append(PyValue::integer(i));
  root.set(PyValue::str("ids"), l);
  std::string text = describe_text(root, 3);
  EXPECT_THAT(text, HasSubstr("dict (2 keys)"));
  EXPECT_THAT(text, HasSubstr("'points': tensor float32 [2, 3]"));
  EXPECT_THAT(text, HasSubstr("'ids': list (5 items)"));
  EXPECT_THAT(text, HasSubstr("... (2 more)"));
  auto j = describe_json(root, 3);
  EXPECT_EQ(j["items"][0]["value"]["shape"], nlohmann::json({2, 3}));
  EXPECT_EQ(j["items"][1]["value"]["more"], 2);
  EXPECT_EQ(j["items"][1]["value"]["items"].size(), 3u);
}

// Hostile shapes: very deep nesting is refused without overflowing the stack (while checking or freeing),
// and heavily shared sub-trees (exponential if walked naively) load and print in bounded time.
TEST(Pickle, DeepAndSharedStructuresAreBounded) {
  const int deep = 200000;
  Asm a;
  for (int i = 0; i < deep; ++i) a.op('(');
  a.op(']');
  for (int i = 0; i < deep; ++i) a.op('l');
  expect_input_error([&] { load_bytes(archive(a.done()), "deep.pt"); }, {"deep.pt", "deeper than 512"});

  Asm s;  // L0 = [], L(k+1) = [Lk, Lk]: 2^60 paths, 61 distinct lists
  s.op(']').op('r').u32(0);
  for (uint32_t k = 0; k < 60; ++k) s.op('(').op('j').u32(k).op('j').u32(k).op('l').op('r').u32(k + 1);
  PyValue v = load_bytes(archive(s.done()), "shared.pt");
  EXPECT_EQ(v.size(), 2u);
  EXPECT_THAT(describe_text(v), HasSubstr("output truncated"));
  EXPECT_LT(describe_json(v).dump().size(), 2000000u);
}
