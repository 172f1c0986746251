#include "eval/paper_report.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "datasets/hand/hand_registry.hpp"
#include "eval/plots.hpp"
#include "eval/report.hpp"
#include "eval/report_doc.hpp"
#include "models/render/canvas.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco::eval {
namespace fs = std::filesystem;
using namespace doc;

fs::path default_paper_reference() { return fs::path(FUNCO_SOURCE_DIR) / "datasets/benchmarks/paper_reference.yaml"; }

namespace {

double number(const YAML::Node& n, const std::string& field, const fs::path& file) {
  if (!n || !n.IsScalar()) fail_input(file.string(), "'" + field + "' must be a number");
  try {
    return n.as<double>();
  } catch (const YAML::Exception&) {
    fail_input(file.string(), "'" + field + "' must be a number, not '" + n.Scalar() + "'");
  }
}
std::optional<double> number_or_null(const YAML::Node& n, const std::string& field, const fs::path& file) {
  if (n && n.IsNull()) return std::nullopt;
  return number(n, field, file);
}
std::map<std::string, double> per_hand(const YAML::Node& n, const std::string& field, const fs::path& file) {
  if (!n || !n.IsMap()) fail_input(file.string(), "'" + field + "' must be a map of hand: value");
  std::map<std::string, double> out;
  for (const auto& kv : n) out[kv.first.Scalar()] = number(kv.second, field + "." + kv.first.Scalar(), file);
  return out;
}
const YAML::Node& sequence(const YAML::Node& n, const std::string& field, const fs::path& file) {
  if (!n || !n.IsSequence()) fail_input(file.string(), "'" + field + "' must be a list");
  return n;
}

}  // namespace

PaperReference load_paper_reference(const fs::path& file) {
  YAML::Node root;
  try {
    root = YAML::Load(read_file(file));
  } catch (const YAML::Exception& e) {
    fail_input(file.string(), std::string("not readable YAML: ") + e.what());
  }
  PaperReference r;
  r.source = root["source"] && root["source"].IsScalar() ? root["source"].Scalar() : "";
  r.success = per_hand(root["success"], "success", file);
  r.seen_mean = number(root["seen_mean"], "seen_mean", file);
  r.unseen_mean = number(root["unseen_mean"], "unseen_mean", file);
  r.seconds_per_grasp = number(root["seconds_per_grasp"], "seconds_per_grasp", file);
  for (const auto& b : sequence(root["baselines"], "baselines", file))
    r.baselines.push_back({b["method"].Scalar(), number_or_null(b["seen"], "baselines.seen", file),
                           number_or_null(b["unseen"], "baselines.unseen", file),
                           number_or_null(b["seconds"], "baselines.seconds", file)});
  for (const auto& a : sequence(root["ablations"], "ablations", file)) {
    PaperReference::Ablation x;
    x.variant = a["variant"].Scalar();
    x.fpa = a["fpa"].as<bool>(), x.cfa = a["cfa"].as<bool>();
    x.success = per_hand(a["success"], "ablations.success", file);
    x.seen_mean = number(a["seen_mean"], "ablations.seen_mean", file);
    x.unseen_mean = number(a["unseen_mean"], "ablations.unseen_mean", file);
    r.ablations.push_back(std::move(x));
  }
  const YAML::Node div = root["diversity"];
  if (!div || !div.IsMap()) fail_input(file.string(), "'diversity' must be a map");
  r.diversity = per_hand(div["ours"], "diversity.ours", file);
  for (const auto& b : sequence(div["baselines"], "diversity.baselines", file))
    r.diversity_baselines.emplace_back(b["method"].Scalar(), number(b["mean"], "diversity.baselines.mean", file));
  for (const auto& s : sequence(root["finger_scaling"], "finger_scaling", file))
    r.finger_scaling.push_back({number(s["scale"], "finger_scaling.scale", file), number(s["seen_min"], "finger_scaling.seen_min", file),
                                number(s["unseen_min"], "finger_scaling.unseen_min", file)});
  return r;
}

namespace {

// One measured row: the records of one result file as one method.
struct Measured {
  MethodStats stats;
  std::vector<std::string> hands;  // order_hands
};

struct Inputs {
  fs::path dir;
  std::vector<std::string> missing;
  std::optional<Measured> load(const fs::path& rel) {
    const fs::path f = dir / rel;
    if (!fs::exists(f)) {
      missing.push_back(rel.string());
      return std::nullopt;
    }
    std::vector<ResultRecord> records = load_results(f);
    for (auto& r : records) r.method = rel.stem().string();
    ReportData d = summarize_report(records, "");
    if (d.stats.empty()) fail_input(f.string(), "holds no results");
    return Measured{std::move(d.stats[0]), d.hands};
  }
};

// Percent of a 0-1 rate, of a per-hand map entry, or "–".
std::string rate_of(const std::map<std::string, double>& m, const std::string& hand) {
  return m.count(hand) ? pct(m.at(hand)) : "–";
}
// The paper's figures as it prints them (two decimals).
std::string ref_of(const std::map<std::string, double>& m, const std::string& hand) {
  return m.count(hand) ? f1(m.at(hand), "%.2f") : "–";
}
std::string ref1(double v) { return f1(v, "%.2f"); }
std::string opt1(const std::optional<double>& v, const char* f = "%.1f") { return v ? f1(*v, f) : "–"; }
std::string hand_heading(const std::string& hand) { return hand + (is_seen_hand(hand) ? " (seen)" : ""); }
// A row's per-hand cells and its seen / unseen means: the paper's (two decimals) or a measured row's.
void append_paper(std::vector<std::string>& row, const std::map<std::string, double>& success, double seen, double unseen,
                  const std::vector<std::string>& hands) {
  for (const auto& h : hands) row.push_back(ref_of(success, h));
  row.insert(row.end(), {ref1(seen), ref1(unseen)});
}
void append_measured(std::vector<std::string>& row, const MethodStats& st, const std::vector<std::string>& hands) {
  for (const auto& h : hands) row.push_back(rate_of(st.success.per_hand, h));
  row.insert(row.end(), {pct(st.seen_mean), pct(st.unseen_mean)});
}
// The two measured rows of Table I, also the rows of the diversity table.
const char* const kTableOneLabels[] = {"paper method (IK only), measured", "ours (the steps after the IK in Commands), measured"};

// Measured hands in their order, then the paper's hands the data folder lacks (ApexHand).
std::vector<std::string> columns(const std::vector<const Measured*>& rows, const std::map<std::string, double>& paper) {
  std::vector<std::string> hands;
  for (const Measured* m : rows)
    for (const auto& h : m->hands) hands.push_back(parse_hand_name(h).base);
  for (const auto& [h, v] : paper) hands.push_back(h);
  return order_hands(hands);
}

void note_missing(Doc& doc, const std::vector<std::string>& files) {
  if (files.empty()) return;
  std::string s = "Not measured yet (run `make paper`): ";
  for (size_t i = 0; i < files.size(); ++i) s += (i ? ", " : "") + files[i];
  doc.p(s + ".");
}

// The two rows of Table I, read once: the paper's method (IK only) and ours.
struct TableOne {
  std::optional<Measured> paper, ours;
  std::vector<std::string> missing;
};

void table_one(Doc& doc, const TableOne& one, const PaperReference& ref) {
  doc.h(2, "Table I: success on the held-out objects");
  const auto& [paper, ours, missing] = one;
  std::vector<const Measured*> rows;
  for (auto* m : {&paper, &ours})
    if (*m) rows.push_back(&**m);
  const std::vector<std::string> hands = columns(rows, ref.success);
  Table t;
  t.head = {"row"};
  for (const auto& h : hands) t.head.push_back(hand_heading(h));
  t.head.insert(t.head.end(), {"Seen mean", "Unseen mean", "protocol only: seen / unseen", "median depth (mm)"});
  std::vector<std::string> row{"FunCo-Grasp, paper (reported, Isaac Gym)"};
  append_paper(row, ref.success, ref.seen_mean, ref.unseen_mean, hands);
  row.insert(row.end(), {"–", "–"});
  t.rows.push_back(row);
  for (size_t i = 0; i < 2; ++i) {
    const auto& m = i == 0 ? paper : ours;
    if (!m) continue;
    std::vector<std::string> r{kTableOneLabels[i]};
    append_measured(r, m->stats, hands);
    r.insert(r.end(), {pct(m->stats.protocol_only_seen_mean) + " / " + pct(m->stats.protocol_only_unseen_mean),
                       f1(m->stats.penetration.median, "%.2f")});
    t.rows.push_back(r);
  }
  doc.table(t);
  doc.p("Measured: success under the validity rule (held, and at most 5 mm inside the object at the grasp pose); "
        "\"protocol only\" counts every held grasp however deep (not physically valid). Means are over the hands "
        "present in each row.");
  note_missing(doc, missing);

  Table b;
  b.head = {"method", "Seen mean", "Unseen mean", "s / grasp"};
  for (const auto& x : ref.baselines)
    b.rows.push_back({x.method + " (paper-reported)", opt1(x.seen, "%.2f"), opt1(x.unseen, "%.2f"), opt1(x.seconds, "%.2f")});
  b.rows.push_back({"FunCo-Grasp (paper-reported)", ref1(ref.seen_mean), ref1(ref.unseen_mean), ref1(ref.seconds_per_grasp)});
  for (size_t i = 0; i < 2; ++i) {
    const auto& m = i == 0 ? paper : ours;
    if (m) b.rows.push_back({kTableOneLabels[i], pct(m->stats.seen_mean), pct(m->stats.unseen_mean), "see the time table"});
  }
  doc.p("Beside the methods of the paper's Table I (their numbers, as the paper reports them):");
  doc.table(b);
}

void table_two(Doc& doc, Inputs& in, const PaperReference& ref) {
  doc.h(2, "Table II: alignment ablations");
  const size_t before = in.missing.size();
  std::vector<std::optional<Measured>> measured;
  for (const auto& a : ref.ablations) measured.push_back(in.load("ablation/" + a.variant + ".eval.json"));
  std::vector<const Measured*> rows;
  for (auto& m : measured)
    if (m) rows.push_back(&*m);
  const std::vector<std::string> hands = columns(rows, ref.ablations.empty() ? std::map<std::string, double>{} : ref.ablations[0].success);
  Table t;
  t.head = {"variant", "FPA", "CFA"};
  for (const auto& h : hands) t.head.push_back(hand_heading(h));
  t.head.insert(t.head.end(), {"Seen mean", "Unseen mean"});
  for (size_t i = 0; i < ref.ablations.size(); ++i) {
    const auto& a = ref.ablations[i];
    std::vector<std::string> r{a.variant + " (paper)", a.fpa ? "yes" : "no", a.cfa ? "yes" : "no"};
    append_paper(r, a.success, a.seen_mean, a.unseen_mean, hands);
    t.rows.push_back(r);
    if (const auto& m = measured[i]) {
      std::vector<std::string> q{a.variant + " (measured)", a.fpa ? "yes" : "no", a.cfa ? "yes" : "no"};
      append_measured(q, m->stats, hands);
      t.rows.push_back(q);
    }
  }
  doc.table(t);
  doc.p("Measured rows: `cpu` models trained from scratch on the same grasps for the same epochs, each with its "
        "representation recorded in the checkpoint, generated with the ours flags on the held-out objects.");
  note_missing(doc, {in.missing.begin() + long(before), in.missing.end()});
}

void finger_scaling(Doc& doc, Inputs& in, const PaperReference& ref, PaperReportOutput& out) {
  doc.h(2, "Finger-length scaling");
  std::vector<std::pair<double, Measured>> runs;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(in.dir / "scaling", ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() < 12 || name[0] != 's' || name.substr(name.size() - 10) != ".eval.json") continue;
    const double s = std::strtod(name.substr(1, name.size() - 11).c_str(), nullptr);
    if (auto m = in.load(fs::path("scaling") / name)) runs.emplace_back(s, std::move(*m));
  }
  if (runs.empty()) return note_missing(doc, {"scaling/s<S>.eval.json"});
  std::sort(runs.begin(), runs.end(), [](auto& a, auto& b) { return a.first < b.first; });
  std::vector<std::string> hands;
  for (const auto& [s, m] : runs)
    for (const auto& h : m.hands) hands.push_back(parse_hand_name(h).base);
  hands = order_hands(hands);
  // Success of the base hand at each scale (the records name the scaled hand).
  auto at = [](const Measured& m, const std::string& hand) {
    for (const auto& [h, v] : m.stats.success.per_hand)
      if (parse_hand_name(h).base == hand) return v;
    return double(NAN);
  };
  Table t;
  t.head = {"hand"};
  for (const auto& [s, m] : runs) t.head.push_back("S = " + f1(s));
  std::vector<std::vector<double>> values(runs.size(), std::vector<double>(hands.size(), NAN));
  for (size_t g = 0; g < hands.size(); ++g) {
    std::vector<std::string> r{hand_heading(hands[g])};
    for (size_t k = 0; k < runs.size(); ++k) r.push_back(pct(values[k][g] = at(runs[k].second, hands[g])));
    t.rows.push_back(r);
  }
  for (bool seen : {true, false}) {
    std::vector<std::string> mean{seen ? "mean seen" : "mean unseen"}, r{seen ? "lowest seen" : "lowest unseen"};
    for (size_t k = 0; k < runs.size(); ++k) {
      double lo = INFINITY, sum = 0;
      int n = 0;
      for (size_t g = 0; g < hands.size(); ++g)
        if (hand_group(hands[g]) == (seen ? HandGroup::seen : HandGroup::unseen) && std::isfinite(values[k][g]))
          lo = std::min(lo, values[k][g]), sum += values[k][g], ++n;
      mean.push_back(n ? pct(sum / n) : "–");
      r.push_back(std::isfinite(lo) ? pct(lo) : "–");
    }
    t.rows.push_back(mean);
    t.rows.push_back(r);
    std::vector<std::string> p{seen ? "lowest seen, paper (reported)" : "lowest unseen, paper (reported)"};
    for (const auto& [s, m] : runs) {
      std::string cell = "–";
      for (const auto& x : ref.finger_scaling)
        if (std::abs(x.scale - s) < 1e-9) cell = "> " + f1(seen ? x.seen_min : x.unseen_min, "%.0f");
      p.push_back(cell);
    }
    t.rows.push_back(p);
  }
  doc.table(t);
  doc.p("Every finger link, its meshes and the joint offsets below it stretched by S along its part's forward axis "
        "(generate --finger-scale S); the scaled hand is what the simulator holds the object with. No retraining.");
  std::vector<std::string> series;
  for (const auto& [s, m] : runs) series.push_back("S = " + f1(s));
  fs::create_directories(in.dir / "plots");
  const fs::path png = in.dir / "plots/finger_scaling.png";
  write_png(png.string(), plot_grouped_bars(hands, series, values, "Success vs finger-length scale", "success rate (%)"));
  out.files.push_back(png);
  doc.image({"plots/finger_scaling.png", "Success per hand at each finger-length scale"});
}

void diversity_and_time(Doc& doc, Inputs& in, const TableOne& one, const PaperReference& ref) {
  doc.h(2, "Diversity and per-grasp time");
  const size_t before = in.missing.size();
  const std::vector<std::string>& seen = hand_split().seen;
  Table d;
  d.head = {"row"};
  for (const auto& h : seen) d.head.push_back(h);
  d.head.push_back("mean");
  auto div = [&](const std::string& key) { return ref.diversity.count(key) ? f1(ref.diversity.at(key), "%.3f") : "–"; };
  std::vector<std::string> r{"FunCo-Grasp, paper (reported, rad)"};
  for (const auto& h : seen) r.push_back(div(h));
  r.push_back(div("mean"));
  d.rows.push_back(r);
  for (size_t i = 0; i < 2; ++i) {
    const auto& m = i == 0 ? one.paper : one.ours;
    if (!m) continue;
    std::vector<std::string> q{kTableOneLabels[i]};
    double sum = 0;
    int n = 0;
    for (const auto& h : seen) {
      const double v = m->stats.diversity.count(h) ? m->stats.diversity.at(h) : NAN;
      q.push_back(f1(v, "%.3f"));
      if (std::isfinite(v)) sum += v, ++n;
    }
    q.push_back(n ? f1(sum / n, "%.3f") : "–");
    d.rows.push_back(q);
  }
  for (const auto& [method, v] : ref.diversity_baselines) {
    std::vector<std::string> q{method + " (paper-reported)"};
    q.insert(q.end(), seen.size(), "");
    q.push_back(f1(v, "%.3f"));
    d.rows.push_back(q);
  }
  doc.p("Diversity: the standard deviation of the successful grasps' configurations (wrist translation and rotation, "
        "joints; docs/design.md §9), per seen hand.");
  doc.table(d);

  const fs::path time_file = in.dir / "time.json";
  if (!fs::exists(time_file)) {
    in.missing.push_back("time.json");
  } else {
    const auto j = nlohmann::json::parse(read_file(time_file), nullptr, false);
    if (j.is_discarded() || !j.contains("results") || !j["results"].is_array())
      fail_input(time_file.string(), "not the output of `funco --json bench generate`");
    std::map<std::string, double> v;
    for (const auto& x : j["results"])
      if (x.contains("name") && x.contains("value") && x["value"].is_number()) v[x["name"].get<std::string>()] = x["value"].get<double>();
    auto cell = [&](const char* name) { return v.count(name) ? f1(v.at(name), "%.3f") : "–"; };
    Table t;
    t.head = {"method", "s / grasp (batch 1)"};
    t.rows.push_back({"FunCo-Grasp, paper (reported, GPU)", ref1(ref.seconds_per_grasp)});
    for (const auto& b : ref.baselines) t.rows.push_back({b.method + " (paper-reported)", opt1(b.seconds, "%.2f")});
    t.rows.push_back({"paper method (IK only), measured: encode + 20 DDIM + IK, one CPU thread (cpu config)", cell("cpu_batch1_seconds_per_grasp")});
    t.rows.push_back({"ours, measured: the committed checkpoint + the steps after the IK, one CPU thread", cell("committed_cpu_batch1_ours_seconds_per_grasp")});
    doc.table(t);
  }
  note_missing(doc, {in.missing.begin() + long(before), in.missing.end()});
}

}  // namespace

PaperReportOutput write_paper_report(const fs::path& dir, const PaperReference& ref) {
  if (!fs::is_directory(dir)) fail_input(dir.string(), "not a folder (the output of `make paper`)");
  PaperReportOutput out;
  Inputs in{dir, {}};
  Doc doc;
  doc.h(1, "FunCo-Grasp: the paper's experiments, measured");
  doc.p("Rows marked \"paper\" or \"paper-reported\" are the paper's own figures (" + ref.source +
        "; Isaac Gym, their protocol), copied from datasets/benchmarks/paper_reference.yaml. Every other number is "
        "measured by the run in this folder (Simbody, the D(R,O) protocol with the validity rule).");
  TableOne one;
  one.paper = in.load("table1/paper.eval.json");
  one.ours = in.load("table1/ours.eval.json");
  one.missing = in.missing;
  table_one(doc, one, ref);
  table_two(doc, in, ref);
  finger_scaling(doc, in, ref, out);
  diversity_and_time(doc, in, one, ref);
  if (fs::exists(dir / "commands.txt")) {
    doc.h(2, "Commands");
    doc.code(read_file(dir / "commands.txt"));
  }
  write_file_atomic(dir / "report.md", doc.md.str());
  write_file_atomic(dir / "report.html", doc.page("FunCo-Grasp: the paper's experiments"));
  out.files.push_back(dir / "report.md");
  out.files.push_back(dir / "report.html");
  std::sort(in.missing.begin(), in.missing.end());
  in.missing.erase(std::unique(in.missing.begin(), in.missing.end()), in.missing.end());
  out.missing = in.missing;
  return out;
}

}  // namespace funco::eval
