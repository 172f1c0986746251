#include "eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "datasets/hand/hand_registry.hpp"
#include "eval/contact_shape.hpp"
#include "eval/plots.hpp"
#include "eval/report_doc.hpp"
#include "eval/viewer.hpp"
#include "models/hand/grasp_gltf.hpp"
#include "pipeline/core/format.hpp"
#include "models/hand/grasp_render.hpp"
#include "models/render/canvas.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco::eval {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace doc;

namespace {

double num(const json& j, const std::string& where) {
  if (!j.is_number()) fail_input(where, "expected a number");
  return j.get<double>();
}
Eigen::VectorXd vec(const json& j, const std::string& where, int size = -1) {
  if (!j.is_array()) fail_input(where, "expected an array of numbers");
  if (size >= 0 && int(j.size()) != size) fail_input(where, "expected " + std::to_string(size) + " numbers");
  Eigen::VectorXd v(Eigen::Index(j.size()));
  for (size_t i = 0; i < j.size(); ++i) v[Eigen::Index(i)] = num(j[i], where);
  return v;
}
std::string str(const json& r, const char* key, const std::string& where, bool required) {
  if (!r.contains(key)) {
    if (required) fail_input(where, std::string("missing \"") + key + "\"");
    return "";
  }
  if (!r[key].is_string()) fail_input(where + "." + key, "expected a string");
  return r[key].get<std::string>();
}
double mean_of(const std::vector<double>& v) {
  if (v.empty()) return NAN;
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

}  // namespace

std::string markdown_alt_text(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
    if (c == ' ' && (out.empty() || out.back() == ' ')) continue;
    if (c == '[' || c == ']' || c == '\\') out += '\\';
    out += c;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// The verdict fields of one simulated grasp (a record, or one engine's entry of it).
static SimResult verdict(const json& r, const std::string& w) {
  if (!r.is_object()) fail_input(w, "expected an object");
  SimResult s;
  if (!r.contains("success") || !r["success"].is_boolean()) fail_input(w + ".success", "expected true or false");
  s.success = r["success"].get<bool>();
  s.failure = str(r, "failure", w, false);
  if (!r.contains("held") || !r["held"].is_boolean() || !r.contains("penetration_m") || !r["penetration_m"].is_number())
    fail_input(w, "no \"held\" or \"penetration_m\" (a result file of simulator version 3 or older: run funco eval again)");
  s.held = r["held"].get<bool>();
  s.penetration = r["penetration_m"].get<double>();
  return s;
}

std::vector<ResultRecord> load_results(const fs::path& path) {
  const std::string where = path.string();
  json j;
  try {
    j = json::parse(read_file(path));
  } catch (const json::parse_error& e) {
    fail_input(where, std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object()) fail_input(where, "expected a JSON object with \"results\"");
  if (!j.contains("results") || !j["results"].is_array()) fail_input(where, "missing \"results\" array");
  const std::string stem = path.stem().string();
  std::vector<ResultRecord> out;
  for (size_t i = 0; i < j["results"].size(); ++i) {
    const json& r = j["results"][i];
    const std::string w = where + ": results[" + std::to_string(i) + "]";
    if (!r.is_object()) fail_input(w, "expected an object");
    ResultRecord rec;
    rec.source = where;
    rec.hand = str(r, "hand", w, true);
    rec.object = str(r, "object", w, true);
    if (rec.hand.empty() || rec.object.empty()) fail_input(w, "empty \"hand\" or \"object\"");
    rec.method = str(r, "method", w, false);
    if (rec.method.empty()) rec.method = stem;
    rec.sim = verdict(r, w);
    if (r.contains("displacement_m") && !r["displacement_m"].is_null())
      rec.sim.displacement = num(r["displacement_m"], w + ".displacement_m");
    // A failed (NaN) simulation writes null or [null, null, null]: the position stays NaN.
    auto all_null = [](const nlohmann::json& a) {
      return a.is_null() || (a.is_array() && std::all_of(a.begin(), a.end(), [](const nlohmann::json& v) { return v.is_null(); }));
    };
    if (r.contains("final_position_m") && !all_null(r["final_position_m"]))
      rec.sim.final_position = vec(r["final_position_m"], w + ".final_position_m", 3);
    if (r.contains("links_in_contact") && r["links_in_contact"].is_number_integer())
      rec.sim.links_in_contact = r["links_in_contact"].get<int>();
    if (r.contains("cpu_s") && r["cpu_s"].is_number()) rec.sim.cpu_seconds = r["cpu_s"].get<double>();
    if (r.contains("engines") && r["engines"].is_object())
      for (auto& [engine, v] : r["engines"].items()) rec.engines[engine] = verdict(v, w + ".engines." + engine);
    if (r.contains("start_penetration_m") && r["start_penetration_m"].is_number())
      rec.sim.start_penetration = r["start_penetration_m"].get<double>();
    if (!r.contains("t") || !r.contains("quat_wxyz") || !r.contains("q")) fail_input(w, "missing \"t\", \"quat_wxyz\" or \"q\"");
    rec.T_w.t = vec(r["t"], w + ".t", 3);
    Eigen::Vector4d qw = vec(r["quat_wxyz"], w + ".quat_wxyz", 4);
    if (!(qw.norm() > 1e-9) || !qw.allFinite()) fail_input(w + ".quat_wxyz", "not a rotation (zero or non-finite)");
    rec.T_w.R = Eigen::Quaterniond(qw[0], qw[1], qw[2], qw[3]).normalized().toRotationMatrix();
    rec.q = vec(r["q"], w + ".q");
    out.push_back(std::move(rec));
  }
  return out;
}

HandGroup hand_group(const std::string& hand) {
  if (hand == "parametric") return HandGroup::other;
  return is_seen_hand(hand) ? HandGroup::seen : HandGroup::unseen;
}

std::vector<std::string> order_hands(std::vector<std::string> hands) {
  std::sort(hands.begin(), hands.end());
  hands.erase(std::unique(hands.begin(), hands.end()), hands.end());
  std::vector<std::string> listed = hand_split().seen;
  listed.insert(listed.end(), hand_split().unseen.begin(), hand_split().unseen.end());
  auto rank = [&](const std::string& h) {
    auto i = std::find(listed.begin(), listed.end(), h) - listed.begin();
    if (i < long(listed.size())) return long(i);
    return long(listed.size()) + (hand_group(h) == HandGroup::unseen ? 0 : 1);
  };
  std::stable_sort(hands.begin(), hands.end(), [&](auto& a, auto& b) { return rank(a) < rank(b); });
  return hands;
}

// Mean of the per-hand rates of s over the hands of group g (NaN when none is present).
static double group_mean(const SuccessSummary& s, HandGroup g) {
  std::vector<double> rates;
  for (auto& [h, rate] : s.per_hand)
    if (hand_group(h) == g) rates.push_back(rate);
  return mean_of(rates);
}

ReportData summarize_report(const std::vector<ResultRecord>& records, const std::string& title) {
  ReportData d;
  d.title = title;
  d.total = records.size();
  std::vector<std::string> hands;
  std::set<std::string> objects;
  for (auto& r : records) {
    if (std::find(d.methods.begin(), d.methods.end(), r.method) == d.methods.end()) d.methods.push_back(r.method);
    hands.push_back(r.hand);
    objects.insert(r.object);
  }
  d.hands = order_hands(hands);
  d.objects.assign(objects.begin(), objects.end());
  for (auto& m : d.methods) {
    MethodStats st;
    st.method = m;
    std::vector<std::string> hn, on;
    std::vector<SimResult> sims;
    for (auto& r : records)
      if (r.method == m) hn.push_back(r.hand), on.push_back(r.object), sims.push_back(r.sim);
    st.success = summarize_success(hn, on, sims);
    st.protocol_only = summarize_success(hn, on, sims, true);
    st.penetration = penetration_stats(sims);
    // Cross-check engines: present on every record of the method, or not reported.
    std::map<std::string, size_t> with;
    for (auto& r : records)
      if (r.method == m)
        for (auto& [e, v] : r.engines) ++with[e];
    for (auto& [e, n] : with) {
      if (n != sims.size()) continue;
      EngineStats es;
      std::vector<SimResult> other;
      for (auto& r : records)
        if (r.method == m) other.push_back(r.engines.at(e));
      es.success = summarize_success(hn, on, other);
      es.protocol_only = summarize_success(hn, on, other, true);
      for (size_t i = 0; i < sims.size(); ++i)
        es.agree_success += sims[i].success == other[i].success, es.agree_held += sims[i].held == other[i].held;
      es.agree_success /= double(sims.size()), es.agree_held /= double(sims.size());
      st.engines[e] = es;
    }
    st.displacement_all = displacement_quantiles(sims);
    for (auto& h : d.hands) {
      std::vector<Pose> T;
      std::vector<Eigen::VectorXd> q;
      std::vector<SimResult> s;
      for (auto& r : records)
        if (r.method == m && r.hand == h) T.push_back(r.T_w), q.push_back(r.q), s.push_back(r.sim);
      if (s.empty()) continue;
      st.grasps[h] = s.size();
      st.successes[h] = size_t(std::count_if(s.begin(), s.end(), [](auto& x) { return x.success; }));
      st.diversity[h] = diversity(T, q, s);
      st.displacement[h] = displacement_quantiles(s);
    }
    st.seen_mean = group_mean(st.success, HandGroup::seen);
    st.unseen_mean = group_mean(st.success, HandGroup::unseen);
    st.protocol_only_seen_mean = group_mean(st.protocol_only, HandGroup::seen);
    st.protocol_only_unseen_mean = group_mean(st.protocol_only, HandGroup::unseen);
    d.stats.push_back(std::move(st));
  }
  return d;
}

ReportText format_report(const ReportData& d, const std::vector<ReportImage>& plots, const std::vector<ReportImage>& renders,
                         const std::vector<std::string>& notes, const std::string& viewer_page) {
  Doc doc;
  doc.h(1, d.title);
  doc.p(std::to_string(d.total) + " grasps, " + std::to_string(d.methods.size()) + " method(s), " +
        std::to_string(d.hands.size()) + " hand(s), " + std::to_string(d.objects.size()) + " object(s).");

  bool any_seen = false, any_unseen = false;
  for (auto& h : d.hands) any_seen |= hand_group(h) == HandGroup::seen, any_unseen |= hand_group(h) == HandGroup::unseen;
  std::string seen_list;
  for (const auto& h : hand_split().seen) seen_list += (seen_list.empty() ? "" : ", ") + h;
  doc.h(2, "Success rate (%)");
  doc.p("A grasp succeeds when it holds under the paper's protocol and is physically valid: its hand at most " +
        f1(1000 * kMaxValidPenetration, "%.0f") + " mm inside the object at the grasp pose. "
        "Per hand: mean over the hand's objects of the per-object success rate; Mean: mean over the hands "
        "(the paper's headline number, Table I). Seen / Unseen: mean over the seen (" + seen_list +
        ": the training hands of datasets/hand_split.yaml) and unseen hands present.");
  Table t;
  t.head = {"Method"};
  for (auto& h : d.hands) t.head.push_back(h + (hand_group(h) == HandGroup::seen ? " (seen)" : hand_group(h) == HandGroup::unseen ? " (unseen)" : ""));
  if (any_seen) t.head.push_back("Seen mean");
  if (any_unseen) t.head.push_back("Unseen mean");
  t.head.push_back("Mean");
  for (auto& st : d.stats) {
    std::vector<std::string> row = {st.method};
    for (auto& h : d.hands) row.push_back(st.success.per_hand.count(h) ? pct(st.success.per_hand.at(h)) : "–");
    if (any_seen) row.push_back(pct(st.seen_mean));
    if (any_unseen) row.push_back(pct(st.unseen_mean));
    row.push_back(pct(st.success.mean_over_hands));
    t.rows.push_back(row);
  }
  doc.table(t);

  doc.h(2, "Success, protocol only, not physically valid (%)");
  doc.p("The paper's protocol alone: every held grasp counts, however deep its hand starts inside the object. A "
        "penalty-contact simulator turns such overlap into grip, so this number is not a success rate of grasps a "
        "real hand could reach; the table above also needs the hand at most " +
        f1(1000 * kMaxValidPenetration, "%.0f") + " mm inside the object at the grasp pose (the validity rule).");
  Table po;
  po.head = {"Method"};
  if (any_seen) po.head.push_back("Seen mean");
  if (any_unseen) po.head.push_back("Unseen mean");
  po.head.push_back("Mean");
  for (auto& st : d.stats) {
    std::vector<std::string> row = {st.method};
    if (any_seen) row.push_back(pct(st.protocol_only_seen_mean));
    if (any_unseen) row.push_back(pct(st.protocol_only_unseen_mean));
    row.push_back(pct(st.protocol_only.mean_over_hands));
    po.rows.push_back(row);
  }
  doc.table(po);

  doc.h(2, "Penetration at the grasp pose (mm)");
  doc.p("The deepest point of the hand's collision geometry inside the object, or of the object's surface inside a "
        "link, on surfaces covered to " + f1(1000 * kDepthResolution, "%.0f") + " mm (models/hand/surface_depth.hpp).");
  Table pt;
  pt.head = {"Method", "Mean", "Median", "p90", "Max", "At most 2 mm (%)"};
  for (auto& st : d.stats)
    pt.rows.push_back({st.method, f1(st.penetration.mean), f1(st.penetration.median), f1(st.penetration.p90),
                       f1(st.penetration.max), pct(st.penetration.share_le_2mm)});
  doc.table(pt);

  bool any_engine = false;
  for (auto& st : d.stats) any_engine |= !st.engines.empty();
  if (any_engine) {
    doc.h(2, "Cross-check engines (%)");
    doc.p("The same grasps simulated by a second engine under the same protocol and validity rule (`funco eval --engines`; "
          "docs/simulation.md). Agreement: the share of grasps with the same verdict as the evaluator's, on success and on "
          "the protocol's verdict alone (held).");
    Table et;
    et.head = {"Method", "Engine", "Success", "Protocol only", "Agreement (success)", "Agreement (held)"};
    for (auto& st : d.stats)
      for (auto& [e, es] : st.engines)
        et.rows.push_back({st.method, e, pct(es.success.mean_over_hands), pct(es.protocol_only.mean_over_hands),
                           pct(es.agree_success), pct(es.agree_held)});
    doc.table(et);
  }

  doc.h(2, "Grasp counts (successes / grasps)");
  Table c;
  c.head = {"Method"};
  for (auto& h : d.hands) c.head.push_back(h);
  c.head.push_back("Total");
  for (auto& st : d.stats) {
    std::vector<std::string> row = {st.method};
    size_t n = 0, s = 0;
    for (auto& h : d.hands) {
      if (!st.grasps.count(h)) {
        row.push_back("–");
        continue;
      }
      row.push_back(std::to_string(st.successes.at(h)) + " / " + std::to_string(st.grasps.at(h)));
      n += st.grasps.at(h), s += st.successes.at(h);
    }
    row.push_back(std::to_string(s) + " / " + std::to_string(n));
    c.rows.push_back(row);
  }
  doc.table(c);

  doc.h(2, "Success rate per object (%)");
  for (auto& st : d.stats) {
    doc.h(3, "Method " + st.method);
    Table o;
    o.head = {"Object"};
    for (auto& h : d.hands) o.head.push_back(h);
    o.head.push_back("Mean over hands");
    for (auto& obj : d.objects) {
      if (!st.success.per_object.count(obj)) continue;
      std::vector<std::string> row = {obj};
      for (auto& h : d.hands) {
        auto it = st.success.per_hand_object.find({h, obj});
        row.push_back(it == st.success.per_hand_object.end()
                          ? "–"
                          : pct(it->second.rate()) + " (" + std::to_string(it->second.successes) + "/" +
                                std::to_string(it->second.grasps) + ")");
      }
      row.push_back(pct(st.success.per_object.at(obj)));
      o.rows.push_back(row);
    }
    doc.table(o);
  }

  doc.h(2, "Diversity of the successful grasps");
  doc.p("Mean over the state dimensions [wrist translation (m), wrist axis-angle (rad), joints (rad or m)] of the "
        "sample standard deviation: mixed state units, comparable between methods on the same hand only. "
        "– means fewer than 2 successes.");
  Table dv;
  dv.head = {"Method"};
  for (auto& h : d.hands) dv.head.push_back(h);
  for (auto& st : d.stats) {
    std::vector<std::string> row = {st.method};
    for (auto& h : d.hands) row.push_back(st.diversity.count(h) ? f1(st.diversity.at(h), "%.3f") : "–");
    dv.rows.push_back(row);
  }
  doc.table(dv);

  doc.h(2, "Object displacement (cm)");
  doc.p("Displacement of the object over the disturbance phases, of every grasp that ran to the end (n); "
        "success requires < 2 cm. Quantiles interpolate linearly (numpy's default).");
  Table dq;
  dq.head = {"Method", "Hand", "n", "min", "p10", "p25", "median", "p75", "p90", "max"};
  auto qrow = [&](const std::string& m, const std::string& h, const Quantiles& q) {
    dq.rows.push_back({m, h, std::to_string(q.n), f1(100 * q.min, "%.2f"), f1(100 * q.p10, "%.2f"), f1(100 * q.p25, "%.2f"),
                       f1(100 * q.median, "%.2f"), f1(100 * q.p75, "%.2f"), f1(100 * q.p90, "%.2f"), f1(100 * q.max, "%.2f")});
  };
  for (auto& st : d.stats) {
    for (auto& h : d.hands)
      if (st.displacement.count(h)) qrow(st.method, h, st.displacement.at(h));
    qrow(st.method, "all", st.displacement_all);
  }
  doc.table(dq);

  if (!plots.empty()) {
    doc.h(2, "Plots");
    for (auto& im : plots) doc.image(im);
  }
  if (!renders.empty()) {
    doc.h(2, "Sample grasps");
    if (!viewer_page.empty()) {
      const std::string what = " (orbit, zoom and pan; hand, object, contact and penetrating points can be switched off).";
      doc.md << "In 3D: [" << viewer_page << "](" << viewer_page << ")" << what << "\n\n";
      doc.html << "<p>In 3D: <a href=\"" << esc(viewer_page) << "\">" << esc(viewer_page) << "</a>" << esc(what) << "</p>\n";
    }
    for (auto& im : renders) doc.image(im);
  }
  if (!notes.empty()) {
    doc.h(2, "Notes");
    for (auto& n : notes) doc.p(n);
  }
  ReportText out;
  out.markdown = doc.md.str();
  out.html = doc.page(d.title);
  return out;
}

namespace {

// Sample grasps to render: successes and failures alternating, in file order.
std::vector<size_t> pick_renders(const std::vector<ResultRecord>& rec, int n) {
  std::vector<size_t> ok, bad, out;
  for (size_t i = 0; i < rec.size(); ++i) (rec[i].sim.success ? ok : bad).push_back(i);
  size_t a = 0, b = 0;
  while (int(out.size()) < n && (a < ok.size() || b < bad.size())) {
    if (a < ok.size()) out.push_back(ok[a++]);
    if (int(out.size()) < n && b < bad.size()) out.push_back(bad[b++]);
  }
  return out;
}

}  // namespace

ReportOutput write_report(const std::vector<fs::path>& results, const fs::path& out, const ReportOptions& opt) {
  if (results.empty()) fail_input("--results", "no result file given");
  std::vector<ResultRecord> records;
  for (auto& p : results) {
    auto r = load_results(p);
    records.insert(records.end(), r.begin(), r.end());
  }
  if (records.empty()) fail_input(results.front().string(), "no results in the given file(s)");
  ReportOutput ro;
  ro.data = summarize_report(records, opt.title);
  const ReportData& d = ro.data;
  std::error_code ec;
  fs::create_directories(out / "plots", ec);
  if (ec) fail_input(out.string(), "cannot create the report folder: " + ec.message());

  std::vector<ReportImage> plots;
  {
    std::vector<std::vector<double>> v;
    for (auto& st : d.stats) {
      std::vector<double> row;
      for (auto& h : d.hands) row.push_back(st.success.per_hand.count(h) ? st.success.per_hand.at(h) : NAN);
      v.push_back(row);
    }
    write_png((out / "plots/success_per_hand.png").string(),
              plot_grouped_bars(d.hands, d.methods, v, "Success rate per hand", "success rate (%)"));
    ro.files.push_back(out / "plots/success_per_hand.png");
    plots.push_back({"plots/success_per_hand.png", "Success rate per hand (mean over objects), one bar per method."});
    std::vector<std::vector<double>> disp(d.methods.size());
    for (auto& r : records) {
      size_t m = size_t(std::find(d.methods.begin(), d.methods.end(), r.method) - d.methods.begin());
      if (std::isfinite(r.sim.displacement)) disp[m].push_back(100 * r.sim.displacement);
    }
    write_png((out / "plots/displacement_hist.png").string(),
              plot_histogram(disp, d.methods, 10.0, 40, 2.0, "2 cm success threshold", "Object displacement",
                             "displacement (cm)"));
    ro.files.push_back(out / "plots/displacement_hist.png");
    plots.push_back({"plots/displacement_hist.png",
                     "Object displacement of the grasps that ran to the end (0.25 cm bins; the last bin holds >= 10 cm)."});
  }

  std::vector<ReportImage> renders;
  std::vector<ViewerGrasp> viewer;
  if (opt.renders > 0) {
    fs::create_directories(out / "renders", ec);
    if (ec) fail_input(out.string(), "cannot create the renders folder: " + ec.message());
    std::map<std::string, std::unique_ptr<LoadedHand>> hands;
    int k = 0;
    // Without a data folder only the parametric hand on demo shapes can be drawn: pick among those.
    auto renderable = [&](const ResultRecord& r) {
      return !opt.data_dir.empty() || (r.hand == "parametric" && is_analytic_object(r.object));
    };
    std::vector<ResultRecord> candidates;
    for (auto& r : records)
      if (renderable(r)) candidates.push_back(r);
    if (candidates.size() < records.size())
      ro.notes.push_back(std::to_string(records.size() - candidates.size()) +
                         " grasp(s) not considered for renders: their hand or object needs the data folder (not found)");
    for (size_t i : pick_renders(candidates, opt.renders)) {
      const ResultRecord& r = candidates[i];
      const std::string label = r.method + " / " + r.hand + " / " + r.object;
      try {
        auto& hp = hands[r.hand];
        if (!hp) hp = std::make_unique<LoadedHand>(load_hand(opt.data_dir, r.hand));
        if (r.q.size() != hp->model.dof())
          fail_input(r.source, label + ": q has " + std::to_string(r.q.size()) + " values, the hand " +
                                   std::to_string(hp->model.dof()) + " joints");
        const auto shape = object_shape(opt.cache_root, opt.data_dir, r.object);
        const TriMesh mesh = shape->mesh();
        auto sdf = [&](const Eigen::Vector3d& p) { return shape->sdf(p); };
        std::string title = label + (r.sim.success ? ": success" : ": failed (" + r.sim.failure + ")");
        auto value_or_dash = [](double v, double unit, const char* suffix) {
          return std::isfinite(v) ? strprintf("%.1f %s", unit * v, suffix) : std::string("-");
        };
        viewer.push_back({title,
                          title + "; displacement " + value_or_dash(r.sim.displacement, 100, "cm") +
                              "; depth at the grasp pose " + value_or_dash(r.sim.penetration, 1000, "mm"),
                          grasp_glb(hp->model, hp->functional, r.T_w, {{"grasp", r.q}}, mesh, sdf)});
        cv::Mat img = render_grasp(hp->model, r.T_w, r.q, mesh.vertices, mesh.triangles, title, 320, sdf);
        std::string file = "renders/grasp_" + std::to_string(k++) + ".png";
        write_png((out / file).string(), img);
        ro.files.push_back(out / file);
        renders.push_back({file, title});
      } catch (const std::exception& e) {  // a render is an illustration: note it, keep the report
        ro.notes.push_back("render of " + label + " skipped: " + e.what());
      }
    }
  }
  if (!viewer.empty())
    for (auto& f : write_viewer(out, viewer)) ro.files.push_back(f);
  ReportText text = format_report(d, plots, renders, ro.notes, viewer.empty() ? "" : "viewer.html");
  write_file_atomic(out / "report.md", text.markdown);
  write_file_atomic(out / "report.html", text.html);
  ro.files.push_back(out / "report.md");
  ro.files.push_back(out / "report.html");
  return ro;
}

}  // namespace funco::eval
