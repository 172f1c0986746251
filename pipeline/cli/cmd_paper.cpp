// `funco paper --dir DIR`: the report of `make paper` (eval/paper_report.hpp): the paper's tables, measured, beside
// the paper's own figures.
#include <sstream>

#include "eval/paper_report.hpp"
#include "pipeline/cli/command.hpp"

namespace funco::cli {
namespace {

Registrar paper_cmd("paper", "write the paper-experiments report (DIR/report.md, .html) from what `make paper` wrote under DIR",
                    [](CLI::App& sub, Globals& g) {
  static std::string dir, reference;
  sub.add_option("--dir", dir, "the folder of `make paper` (PAPER_DIR, default out/paper)")->required();
  sub.add_option("--reference", reference, "the paper's figures (default: datasets/benchmarks/paper_reference.yaml)");
  sub.callback([&g] {
    const auto ref = eval::load_paper_reference(reference.empty() ? eval::default_paper_reference() : std::filesystem::path(reference));
    const auto r = eval::write_paper_report(dir, ref);
    std::ostringstream text;
    text << "paper report: " << dir << "/report.md, " << dir << "/report.html\n";
    for (const auto& m : r.missing) text << "  not measured yet: " << m << "\n";
    std::vector<std::string> files;
    for (const auto& f : r.files) files.push_back(f.string());
    emit(g, nlohmann::json{{"dir", dir}, {"files", files}, {"missing", r.missing}}, text.str());
  });
});

}  // namespace
}  // namespace funco::cli
