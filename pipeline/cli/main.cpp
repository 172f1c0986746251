// funco: one executable, one subcommand per job. Exit codes: 0 ok, 2 bad input, 1 internal failure.
#include <cstdio>
#include <iostream>

#include "datasets/hand/hand_registry.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/paths.hpp"

namespace funco::cli {

std::vector<CommandEntry>& commands() {
  static std::vector<CommandEntry> list;
  return list;
}
std::vector<std::pair<std::string, BenchFn>>& benches() {
  static std::vector<std::pair<std::string, BenchFn>> list;
  return list;
}
Registrar::Registrar(std::string name, std::string help, Setup setup) {
  commands().push_back({std::move(name), std::move(help), std::move(setup)});
}
BenchRegistrar::BenchRegistrar(std::string area, BenchFn fn) { benches().emplace_back(std::move(area), std::move(fn)); }

std::filesystem::path Globals::data_dir() const { return require_data_dir(data); }
std::filesystem::path Globals::optional_data_dir() const { return find_data_dir(data); }
std::filesystem::path Globals::cache_dir() const { return funco::cache_dir(cache); }

void emit(const Globals& g, const nlohmann::json& result, const std::string& text) {
  if (g.json) std::cout << result.dump() << std::endl;
  else std::cout << text << std::flush;
}

}  // namespace funco::cli

int main(int argc, char** argv) {
  using namespace funco::cli;
  CLI::App app{"funco: cross-embodiment dexterous grasp generation (FunCo-Grasp in C++)"};
  Globals g;
  app.add_option("--data", g.data, "data folder (default $FUNCO_DATA, else ../shared/data)");
  app.add_option("--cache", g.cache, "cache folder (default $FUNCO_CACHE, else ./cache)");
  app.add_flag("--json", g.json, "print the result as one JSON object on stdout");
  app.add_option("--jobs,-j", g.jobs, "worker threads (default: all cores)")->check(CLI::Range(0, 1024));
  // Applied as parsed, before any command runs; repeatable, searched before $FUNCO_ANNOTATIONS and the shipped folder.
  app.add_option_function<std::vector<std::string>>(
         "--annotations",
         [](const std::vector<std::string>& dirs) {
           for (const auto& d : dirs) funco::add_annotation_dir(d);
         },
         "a folder of hand annotations (<hand>.yaml), searched before $FUNCO_ANNOTATIONS (colon-separated) and the "
         "shipped datasets/annotations; repeatable")
      ->trigger_on_parse();
  app.require_subcommand(1);
  auto& list = commands();
  std::sort(list.begin(), list.end(), [](auto& a, auto& b) { return a.name < b.name; });
  for (auto& c : list) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    sub->fallthrough();  // global options may follow the subcommand
    c.setup(*sub, g);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const funco::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
