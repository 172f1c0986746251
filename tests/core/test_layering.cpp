// The source tree's layering (docs/architecture.md): the include graph between module folders (the first two
// levels of a path: models/hand, datasets/grasps, pipeline/core; a file right under a top-level folder belongs to
// that folder, as stages/) has no cycle. A new include that closes one fails here with the cycle and, per edge, a
// file that makes it.
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kTopFolders = {"pipeline", "stages", "datasets", "models", "training", "eval"};

// module -> (module it includes -> one file that does)
using FolderGraph = std::map<std::string, std::map<std::string, std::string>>;

std::string module_of(const std::string& relative) {
  const auto first = relative.find('/');
  if (first == std::string::npos) return relative;
  const auto second = relative.find('/', first + 1);
  return second == std::string::npos ? relative.substr(0, first) : relative.substr(0, second);
}

bool is_top_folder(const std::string& module) {
  const std::string top = module.substr(0, module.find('/'));
  for (const auto& t : kTopFolders)
    if (t == top) return true;
  return false;
}

FolderGraph include_graph(const fs::path& root) {
  const std::regex include_line(R"re(^\s*#\s*include\s+"([^"]+)")re");
  FolderGraph g;
  for (const auto& top : kTopFolders) {
    if (!fs::is_directory(root / top)) continue;
    for (const auto& e : fs::recursive_directory_iterator(root / top)) {
      const auto ext = e.path().extension();
      if (!e.is_regular_file() || (ext != ".cpp" && ext != ".hpp")) continue;
      const std::string file = fs::relative(e.path(), root).generic_string();
      const std::string from = module_of(file);
      std::ifstream in(e.path());
      std::smatch m;
      for (std::string line; std::getline(in, line);) {
        if (!std::regex_search(line, m, include_line)) continue;
        const std::string to = module_of(m[1].str());
        if (to != from && is_top_folder(to)) g[from].emplace(to, file);
      }
    }
  }
  return g;
}

// A cycle as the modules along it (first == last), or nothing. Depth-first search with the path on a stack.
std::optional<std::vector<std::string>> find_cycle(const FolderGraph& g) {
  std::map<std::string, int> state;  // 0 unseen, 1 on the path, 2 done
  std::vector<std::string> path;
  std::optional<std::vector<std::string>> found;
  std::function<void(const std::string&)> visit = [&](const std::string& v) {
    state[v] = 1;
    path.push_back(v);
    if (auto it = g.find(v); it != g.end())
      for (const auto& [w, file] : it->second) {
        if (found) break;
        if (state[w] == 1) {
          auto start = std::find(path.begin(), path.end(), w);
          found = std::vector<std::string>(start, path.end());
          found->push_back(w);
        } else if (state[w] == 0) {
          visit(w);
        }
      }
    path.pop_back();
    state[v] = 2;
  };
  for (const auto& [v, edges] : g)
    if (!found && state[v] == 0) visit(v);
  return found;
}

std::string describe(const FolderGraph& g, const std::vector<std::string>& cycle) {
  std::string s;
  for (size_t i = 0; i + 1 < cycle.size(); ++i)
    s += cycle[i] + " -> " + cycle[i + 1] + " (" + g.at(cycle[i]).at(cycle[i + 1]) + ")\n";
  return s;
}

}  // namespace

TEST(Layering, CycleFinderFindsAConstructedCycleAndPassesALayeredGraph) {
  FolderGraph layered = {{"models/mesh", {{"models/geometry", "a.hpp"}}},
                         {"models/hand", {{"models/mesh", "b.hpp"}, {"models/geometry", "c.hpp"}}}};
  EXPECT_FALSE(find_cycle(layered));
  FolderGraph cyclic = layered;
  cyclic["models/geometry"]["models/hand"] = "d.hpp";
  auto cycle = find_cycle(cyclic);
  ASSERT_TRUE(cycle);
  EXPECT_EQ(cycle->front(), cycle->back());
  EXPECT_GE(cycle->size(), 3u);
  EXPECT_NE(describe(cyclic, *cycle).find("d.hpp"), std::string::npos);
}

TEST(Layering, ModuleFoldersIncludeEachOtherWithoutCycles) {
  const fs::path root = FUNCO_SOURCE_DIR;
  const FolderGraph g = include_graph(root);
  ASSERT_TRUE(g.count("models/hand")) << "no includes found under " << root << ": wrong source root?";
  if (auto cycle = find_cycle(g)) FAIL() << "include cycle between module folders:\n" << describe(g, *cycle);
}
