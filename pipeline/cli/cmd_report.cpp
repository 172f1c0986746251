// `funco report --results A.json [B.json ...] --out DIR`: Markdown + HTML evaluation report (eval/report.hpp).
#include <sstream>

#include "eval/report.hpp"
#include "pipeline/cli/command.hpp"

namespace funco::cli {
namespace {

Registrar report_cmd("report", "write an evaluation report (report.md, report.html, PNG plots and grasp renders) from result files of `funco eval --out`",
                     [](CLI::App& sub, Globals& g) {
  static std::vector<std::string> results;
  static std::string out, title = "FunCo-Grasp evaluation report";
  static int renders = 4;
  sub.add_option("--results", results, "result JSON files (one per method; an empty \"method\" uses the file stem)")
      ->required();
  sub.add_option("--out", out, "output folder")->required();
  sub.add_option("--title", title, "report title");
  sub.add_option("--renders", renders, "sample grasps to render, successes and failures alternating (0 = none)")->check(CLI::Range(0, 1000));
  sub.callback([&g] {
    eval::ReportOptions opt;
    opt.title = title;
    opt.renders = renders;
    opt.data_dir = g.optional_data_dir();
    opt.cache_root = g.cache_dir();
    std::vector<std::filesystem::path> files(results.begin(), results.end());
    auto r = eval::write_report(files, out, opt);
    nlohmann::json j = {{"out", out}, {"grasps", r.data.total}, {"methods", r.data.methods},
                        {"hands", r.data.hands}, {"notes", r.notes}, {"methods_mean_success", nlohmann::json::object()}};
    std::ostringstream text;
    text << "report: " << out << "/report.md, " << out << "/report.html (" << r.data.total << " grasps)\n";
    for (auto& st : r.data.stats) {
      j["methods_mean_success"][st.method] = st.success.mean_over_hands;
      text << "  " << st.method << ": mean success over hands " << 100 * st.success.mean_over_hands << " %\n";
    }
    for (auto& n : r.notes) text << "  note: " << n << "\n";
    emit(g, j, text.str());
  });
});

}  // namespace
}  // namespace funco::cli
