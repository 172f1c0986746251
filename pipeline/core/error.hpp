#pragma once
// Error types shared by every stage. The CLI maps InputError to exit code 2 and anything else to 1.
#include <stdexcept>
#include <string>

namespace funco {

// Bad input from the user or the data folder: malformed file, missing file, wrong shape, NaN.
// The message always starts with the file (or option) it is about.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A cache file that is truncated or fails its checksum: stages rebuild it instead of trusting it.
struct CorruptCache : InputError {
  using InputError::InputError;
};

[[noreturn]] inline void fail_input(const std::string& where, const std::string& what) {
  throw InputError(where + ": " + what);
}

}  // namespace funco
