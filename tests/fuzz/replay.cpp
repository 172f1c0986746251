// Deterministic stand-in for libFuzzer under g++ (`make test`, `make test-asan`): every file of the given folders,
// then mutations of them from a fixed seed until --inputs inputs have run. The mutations are the ones that find
// reader bugs: bit flips, interesting bytes, interesting integers over size fields, numeric and structural text
// tokens, truncation, insertion, deletion, duplication and splicing. Files of --valid folders must be accepted
// (the committed seeds still parse). Anything but an accept or an InputError fails the run, naming the input, and
// `--dump K FILE` writes input K (the sequence does not depend on the outcomes) for a regression test.
//   fuzz_replay_<reader> [--inputs N] [--dump K FILE] [--valid DIR]... [DIR | FILE]...
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <random>
#include <string>
#include <typeinfo>
#include <vector>

#include "pipeline/core/io.hpp"
#include "tests/fuzz/fuzz_target.hpp"

namespace fs = std::filesystem;

namespace {

struct Input {
  std::string bytes;
  std::string from;  // the file it is, or was mutated from
  bool must_accept = false;
};

struct Options {
  size_t inputs = 0;  // total, seeds included; 0: the seeds only
  long dump = -1;
  std::string dump_to;
  std::vector<Input> seeds;
};

// The regular files of `p` in name order (or `p` itself), so the input sequence is the same on every machine.
void add_seeds(const fs::path& p, bool must_accept, std::vector<Input>& out) {
  std::vector<fs::path> files;
  if (fs::is_directory(p)) {
    for (auto& e : fs::directory_iterator(p))
      if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
  } else {
    files.push_back(p);
  }
  for (auto& f : files) out.push_back({funco::read_file(f), f.string(), must_accept});
}

Options parse_args(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw funco::InputError(a + ": needs a value");
      return argv[++i];
    };
    if (a == "--inputs") o.inputs = std::stoul(next());
    else if (a == "--valid") add_seeds(next(), true, o.seeds);
    else if (a == "--dump") o.dump = std::stol(next()), o.dump_to = next();
    else add_seeds(a, false, o.seeds);
  }
  if (o.seeds.empty()) throw funco::InputError("no seed inputs given (usage: [--inputs N] [--valid DIR]... [DIR|FILE]...)");
  return o;
}

class Mutator {
 public:
  explicit Mutator(const std::vector<Input>& pool) : pool_(pool) {}

  Input next() {
    const Input& base = pool_[below(pool_.size())];
    Input in{base.bytes, base.from, false};
    const size_t rounds = 1 + below(4);
    for (size_t r = 0; r < rounds; ++r) mutate(in.bytes);
    in.from = "mutation of " + base.from;
    return in;
  }

 private:
  size_t below(size_t n) { return n ? size_t(rng_() % n) : 0; }

  void mutate(std::string& s) {
    static const char kBytes[] = {'\0', '\x01', '\x7f', '\x80', '\xff', '0', '9', '-', '.', 'e', ',', '\n', '"', '{', '}', '[', ']', ':', ' '};
    static const char* const kTokens[] = {"0", "-1", "1e309", "nan", "-inf", "18446744073709551616", "4294967296",
                                          "99999999999", "1e-320", "null", "[]", "{}", "\"\"", "[[[[[[[[", "- ", "& a", "*a", "!!binary"};
    const size_t at = below(s.size() + 1);
    switch (below(8)) {
      case 0:
        if (!s.empty()) s[at % s.size()] ^= char(1 << below(8));
        break;
      case 1:
        if (!s.empty()) s[at % s.size()] = kBytes[below(sizeof kBytes)];
        break;
      case 2: put_integer(s, at); break;
      case 3: s.resize(at); break;
      case 4: s.insert(at, below(2) ? std::string(kTokens[below(std::size(kTokens))]) : std::string(1 + below(8), char(rng_()))); break;
      case 5: s.erase(at, 1 + below(16)); break;
      case 6: s.insert(at, s.substr(below(s.size() + 1), 1 + below(64))); break;
      default: {
        const std::string& other = pool_[below(pool_.size())].bytes;
        s = s.substr(0, at) + other.substr(below(other.size() + 1));
      }
    }
  }

  // Over a length or count field: an extreme value, or one just past the data.
  void put_integer(std::string& s, size_t at) {
    const uint64_t kValues[] = {0, 1, 0x7f, 0x80, 0xff, 0xffff, 0x7fffffff, 0x80000000, 0xffffffff, uint64_t(1) << 32,
                                uint64_t(1) << 62, ~uint64_t(0), s.size(), s.size() + 1};
    const uint64_t v = kValues[below(std::size(kValues))];
    const size_t width = size_t(1) << below(4);  // 1, 2, 4 or 8 bytes, little-endian
    if (s.size() < width) return;
    std::memcpy(s.data() + std::min(at, s.size() - width), &v, width);
  }

  const std::vector<Input>& pool_;
  std::mt19937_64 rng_{0x5eedf00d};
};

// What a crash handler can print: set before each input runs (a copy: the handler may run after main returns).
size_t g_index = 0;
char g_from[512] = "";

void write_str(const char* s) { (void)!::write(2, s, std::strlen(s)); }

extern "C" void on_fatal(int sig) {
  char digits[24];
  int n = 0;
  for (size_t v = g_index; n == 0 || v; v /= 10) digits[n++] = char('0' + v % 10);
  write_str("fuzz replay: crashed on input ");
  while (n) (void)!::write(2, &digits[--n], 1);
  write_str(" (");
  write_str(g_from);
  write_str("); `--dump K FILE` writes it\n");
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

// Runs one input; false (with the reason printed) when it is a finding.
bool run(const Input& in, size_t index) {
  g_index = index;
  std::snprintf(g_from, sizeof g_from, "%s", in.from.c_str());
  try {
    if (funco::fuzz::fuzz_one(in.bytes) || !in.must_accept) return true;
    std::fprintf(stderr, "fuzz replay: seed %s is rejected by the reader (format changed? regenerate the seeds: "
                         "fuzz_seeds tests/fuzz/corpus)\n", in.from.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz replay: input %zu (%s): unexpected %s: %s; `--dump %zu FILE` writes it\n", index,
                 in.from.c_str(), typeid(e).name(), e.what(), index);
  } catch (...) {
    std::fprintf(stderr, "fuzz replay: input %zu (%s): unexpected non-std exception\n", index, in.from.c_str());
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  try {
    o = parse_args(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz replay: %s\n", e.what());
    return 2;
  }
  for (int sig : {SIGSEGV, SIGABRT, SIGFPE, SIGBUS, SIGILL}) ::signal(sig, on_fatal);
  const auto t0 = std::chrono::steady_clock::now();
  Mutator mutator(o.seeds);
  const size_t total = std::max({o.inputs, o.seeds.size(), size_t(o.dump + 1)});
  size_t failures = 0;
  for (size_t i = 0; i < total; ++i) {
    const Input in = i < o.seeds.size() ? o.seeds[i] : mutator.next();
    if (long(i) == o.dump) {
      funco::write_file_atomic(o.dump_to, in.bytes);
      std::printf("input %zu (%s) written to %s\n", i, in.from.c_str(), o.dump_to.c_str());
      return 0;
    }
    if (o.dump < 0 && !run(in, i)) ++failures;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("fuzz replay: %zu inputs (%zu seeds) in %.1f s, %zu findings\n", total, o.seeds.size(), s, failures);
  return failures ? 1 : 0;
}
