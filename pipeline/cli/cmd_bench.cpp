// `funco bench AREA`: runs one registered benchmark area and prints its results, each with the
// baseline measured in the same run and the ratio to it.
#include <cstdio>
#include <sstream>

#include "pipeline/cli/command.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/dist/distributed.hpp"

namespace funco::cli {
namespace {

Registrar reg("bench", "run a benchmark area (hands, objects, autograd, eval, synth, generate, train; train also under mpirun)", [](CLI::App& sub, Globals& g) {
  static std::string area;
  sub.add_option("area", area, "benchmark area")->required();
  sub.callback([&g] {
    if (dist::size() > 1 && area != "train") throw InputError("bench " + area + ": runs in one process; under mpirun only bench train");
    for (auto& [name, fn] : benches()) {
      if (name != area) continue;
      auto results = fn(g);
      nlohmann::json out = {{"bench", area}, {"results", nlohmann::json::array()}};
      std::ostringstream text;
      for (auto& r : results) {
        auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
        out["results"].push_back(
            {{"name", r.name}, {"value", r.value}, {"unit", r.unit}, {"baseline", opt(r.baseline)}, {"ratio", opt(r.ratio)}});
        char line[256];
        std::snprintf(line, sizeof line, "%-48s %12.4g %-10s", r.name.c_str(), r.value, r.unit.c_str());
        text << line;
        if (r.baseline) text << "  baseline " << *r.baseline;
        if (r.ratio) text << "  ratio " << *r.ratio;
        text << "\n";
      }
      emit(g, out, text.str());
      return;
    }
    std::string known;
    for (auto& [name, fn] : benches()) known += " " + name;
    throw InputError("bench: unknown area '" + area + "' (known:" + known + ")");
  });
});

}  // namespace
}  // namespace funco::cli
