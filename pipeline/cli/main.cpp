// funco: one executable, one subcommand per job. Exit codes: 0 ok, 2 bad input, 1 internal failure.
#include <algorithm>
#include <cstdio>
#include <iostream>

#include "datasets/hand/hand_registry.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/paths.hpp"
#include "pipeline/dist/distributed.hpp"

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
  if (funco::dist::rank() != 0) return;  // under mpirun rank 0 reports for all
  if (g.json) std::cout << result.dump() << std::endl;
  else std::cout << text << std::flush;
}

}  // namespace funco::cli

namespace {

// The sub-commands that run as one job over several mpirun ranks (docs/scaling.md); any other is refused there.
// Their modes that run in one process refuse by themselves (eval --demo, bench other than train, generate --hand,
// grasps other than --build and --filter).
bool runs_distributed(const std::string& name) {
  for (const char* n : {"train", "bench", "eval", "generate", "grasps"})
    if (name == n) return true;
  return false;
}

// Under mpirun an error on one rank would leave the others waiting for it: every rank ends with the same code.
int finish(int code) {
  if (code != 0 && funco::dist::size() > 1) funco::dist::abort(code);
  funco::dist::finalize();
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace funco::cli;
  try {
    funco::dist::init(argc, argv);
  } catch (const funco::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return 1;
  }
  const std::string where = funco::dist::size() > 1 ? " (rank " + std::to_string(funco::dist::rank()) + " of " +
                                                          std::to_string(funco::dist::size()) + ")" : "";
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
    if (funco::dist::size() > 1)
      for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto c = std::find_if(list.begin(), list.end(), [&](auto& e) { return e.name == a; });
        if (c == list.end()) continue;
        if (!runs_distributed(a))
          throw funco::InputError(a + ": runs in one process; of the sub-commands only train, bench, eval, generate and grasps run under mpirun");
        break;
      }
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = funco::dist::rank() == 0 ? app.exit(e) : (e.get_exit_code() == 0 ? 0 : 2);
    return finish(code == 0 ? 0 : 2);
  } catch (const funco::InputError& e) {
    std::cerr << "error" << where << ": " << e.what() << "\n";
    return finish(2);
  } catch (const std::exception& e) {
    std::cerr << "internal error" << where << ": " << e.what() << "\n";
    return finish(1);
  }
  return finish(0);
}
