#pragma once
// Subcommand registry of the `funco` CLI. Each cmd_*.cpp registers itself with a static Registrar,
// so adding a command touches one new file only.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace funco::cli {

struct Globals {
  std::string data;   // --data
  std::string cache;  // --cache
  bool json = false;  // --json: print one JSON object on stdout as the result
  int jobs = 0;       // --jobs (0 = all cores)
  std::filesystem::path data_dir() const;       // InputError when absent
  std::filesystem::path optional_data_dir() const;  // empty when absent
  std::filesystem::path cache_dir() const;
};

// Prints the result: the JSON object with --json, otherwise the human-readable text.
void emit(const Globals& g, const nlohmann::json& result, const std::string& text);

using Setup = std::function<void(CLI::App& sub, Globals& g)>;
struct Registrar {
  Registrar(std::string name, std::string help, Setup setup);
};

struct BenchResult {
  std::string name;
  double value;
  std::string unit;
  std::optional<double> baseline;  // same unit, measured in the same run
  std::optional<double> ratio;
};
using BenchFn = std::function<std::vector<BenchResult>(const Globals&)>;
struct BenchRegistrar {
  BenchRegistrar(std::string area, BenchFn fn);
};

struct CommandEntry {
  std::string name, help;
  Setup setup;
};
std::vector<CommandEntry>& commands();
std::vector<std::pair<std::string, BenchFn>>& benches();

}  // namespace funco::cli
