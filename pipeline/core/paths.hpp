#pragma once
// Where the data folder and the cache live.
#include <filesystem>
#include <string>

namespace funco {

// Resolves the data folder: explicit option, else $FUNCO_DATA, else ../shared/data next to the current
// directory or next to the source tree. Returns an empty path when none exists.
std::filesystem::path find_data_dir(const std::string& option = "");

// Like find_data_dir, but an absent folder is an InputError that says how to point at one.
std::filesystem::path require_data_dir(const std::string& option = "");

// Cache root: explicit option, else $FUNCO_CACHE, else ./cache.
std::filesystem::path cache_dir(const std::string& option = "");

// Scratch directory for tests: $FUNCO_TEST_TMP or the system temp dir, plus a unique suffix.
std::filesystem::path make_temp_dir(const std::string& tag);

}  // namespace funco
