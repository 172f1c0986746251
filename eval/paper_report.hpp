#pragma once
// `funco paper` (docs/experiments.md): the paper's experiments as `make paper` measured them, set beside the
// paper's own figures (datasets/benchmarks/paper_reference.yaml, always labelled as the paper's). It reads what the
// make target wrote under DIR:
//   table1/paper.eval.json, table1/ours.eval.json  Table I: the paper's method (IK only) and ours, held-out objects
//   ablation/<variant>.eval.json                   Table II: models trained without FPA / CFA (variants of the YAML)
//   scaling/s<S>.eval.json                         finger-length scaling, S printed with one decimal (s0.8 ... s1.2)
//   time.json                                      `funco --json bench generate` (per-grasp time, batch 1)
//   commands.txt                                   the commands that made them, printed verbatim
// and writes DIR/report.md, DIR/report.html and DIR/plots/finger_scaling.png. Every measured number comes from
// those files; a missing file leaves its section with a note naming it.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace funco::eval {

struct PaperReference {
  std::string source;
  std::map<std::string, double> success;  // Table I, % per hand
  double seen_mean = 0, unseen_mean = 0, seconds_per_grasp = 0;
  struct Baseline {
    std::string method;
    std::optional<double> seen, unseen, seconds;
  };
  std::vector<Baseline> baselines;
  struct Ablation {
    std::string variant;
    bool fpa = true, cfa = true;
    std::map<std::string, double> success;
    double seen_mean = 0, unseen_mean = 0;
  };
  std::vector<Ablation> ablations;
  std::map<std::string, double> diversity;  // ours per seen hand and "mean" (rad)
  std::vector<std::pair<std::string, double>> diversity_baselines;
  struct Scaling {
    double scale = 1, seen_min = 0, unseen_min = 0;
  };
  std::vector<Scaling> finger_scaling;
};

// The shipped datasets/benchmarks/paper_reference.yaml.
std::filesystem::path default_paper_reference();
// InputError naming the file and the field.
PaperReference load_paper_reference(const std::filesystem::path& file);

struct PaperReportOutput {
  std::vector<std::filesystem::path> files;  // written
  std::vector<std::string> missing;          // inputs not found (their sections say so)
};
PaperReportOutput write_paper_report(const std::filesystem::path& dir, const PaperReference& ref);

}  // namespace funco::eval
