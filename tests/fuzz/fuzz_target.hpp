#pragma once
// One fuzz target per reader (docs/formats.md, "Fuzzing"): fuzz_one feeds the bytes to the reader's public entry.
// A documented rejection (InputError, CorruptCache) is a clean outcome; any other exception, a crash, a sanitizer
// report, an out-of-memory or a hang is a finding. The same target builds two ways: with libFuzzer
// (libfuzzer_main.cpp, clang, `make fuzz`) and with a deterministic replay driver (replay.cpp, g++, `make test`).
#include <filesystem>
#include <string>
#include <string_view>

#include "pipeline/core/error.hpp"

namespace funco::fuzz {

// Defined by each target: true when the reader accepted `bytes` as they are.
bool fuzz_one(std::string_view bytes);

// Runs the reader call f: true when it returns, false when it rejects the input with an InputError.
template <class F>
bool accepts(F&& f) {
  try {
    f();
    return true;
  } catch (const InputError&) {
    return false;
  }
}

// For readers that only take a path: `bytes` written to `name` in a folder of this process's own.
std::filesystem::path scratch_file(const std::string& name, std::string_view bytes);

}  // namespace funco::fuzz
