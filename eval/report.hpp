#pragma once
// `funco report`: offline evaluation reports (docs/design.md §9, §12) from the result JSON files of `funco eval --out`.
// Numbers come from eval/metrics.hpp; this module only groups the records, lays out the tables and writes
// report.md, report.html (inline CSS, images as relative PNG links) and the PNG plots / renders.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "eval/metrics.hpp"
#include "eval/simulator.hpp"
#include "models/geometry/pose.hpp"

namespace funco::eval {

// One evaluated grasp as read back from a result file.
struct ResultRecord {
  std::string hand, object, method;
  SimResult sim;  // success, held, failure, penetration, displacement (NaN when null), final_position,
                  // links_in_contact, cpu_seconds
  Pose T_w;
  Eigen::VectorXd q;
  std::map<std::string, SimResult> engines;  // cross-check engines' verdicts ("engines" of funco eval --engines)
  std::string source;  // the result file
};

// Reads a result file; an empty "method" becomes the file's stem. InputError naming the file and the problem.
std::vector<ResultRecord> load_results(const std::filesystem::path& path);

// Hands in the split's order (datasets/hand_split.yaml: seen, then the listed unseen), then other unseen hands
// (annotated by a user), then the built-in parametric hand; alphabetical within the last two; duplicates removed.
// hand_group: seen when the split says so, `other` for the parametric test hand, unseen for every other hand.
std::vector<std::string> order_hands(std::vector<std::string> hands);
enum class HandGroup { seen, unseen, other };
// A caption as Markdown image alt text: one line (newlines, which SimTK exception texts carry, become spaces),
// brackets and backslashes escaped.
std::string markdown_alt_text(const std::string& s);
HandGroup hand_group(const std::string& hand);

struct EngineStats {
  SuccessSummary success, protocol_only;
  double agree_success = 0, agree_held = 0;  // share of grasps with the evaluator's verdict
};

struct MethodStats {
  std::string method;
  SuccessSummary success;                 // over this method's records
  std::map<std::string, double> diversity;  // per hand, mixed state units; NaN with < 2 successes
  std::map<std::string, size_t> grasps, successes;  // per hand
  std::map<std::string, Quantiles> displacement;    // per hand
  Quantiles displacement_all;
  double seen_mean = NAN, unseen_mean = NAN;  // mean of per-hand rates over the hands of the group present
  SuccessSummary protocol_only;  // held grasps however deep they are: "protocol only, not physically valid"
  double protocol_only_seen_mean = NAN, protocol_only_unseen_mean = NAN;
  PenetrationStats penetration;  // depth at the grasp pose, over this method's records
  std::map<std::string, EngineStats> engines;  // engines every record of the method was also simulated by
};

struct ReportData {
  std::string title;
  std::vector<std::string> methods;  // in order of first appearance
  std::vector<std::string> hands;    // order_hands
  std::vector<std::string> objects;  // sorted
  std::vector<MethodStats> stats;    // one per method
  size_t total = 0;
};
ReportData summarize_report(const std::vector<ResultRecord>& records, const std::string& title);

struct ReportImage {
  std::string file;     // relative to the report folder
  std::string caption;
};
struct ReportText {
  std::string markdown, html;
};
// Tables, numbers and image links (no file I/O). notes: lines shown under "Notes" (skipped renders...);
// viewer_page: the interactive 3D page of the sample grasps (eval/viewer.hpp), linked when not empty.
ReportText format_report(const ReportData& data, const std::vector<ReportImage>& plots,
                         const std::vector<ReportImage>& renders, const std::vector<std::string>& notes,
                         const std::string& viewer_page = "");

struct ReportOptions {
  std::string title = "FunCo-Grasp evaluation report";
  int renders = 4;                   // sample grasps to render (successes and failures alternating)
  std::filesystem::path data_dir;    // empty: renders needing the data folder are skipped with a note
  std::filesystem::path cache_root;  // object cache
};
struct ReportOutput {
  ReportData data;
  std::vector<std::filesystem::path> files;  // every file written
  std::vector<std::string> notes;
};
// Reads the result files, writes out/report.md, out/report.html, out/plots/*.png, out/renders/*.png atomically.
ReportOutput write_report(const std::vector<std::filesystem::path>& results, const std::filesystem::path& out,
                          const ReportOptions& opt);

}  // namespace funco::eval
