#include "datasets/grasps/text_io.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <map>

#include <nlohmann/json.hpp>

#include "datasets/grasps/cmap.hpp"
#include "datasets/grasps/grasp_set.hpp"
#include "datasets/torch/pt.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/io.hpp"

namespace fs = std::filesystem;

namespace funco::grasps {
namespace {

constexpr double kQuatTol = 1e-3;  // |‖q‖ - 1| up to this is rounding in the producer: normalise silently

std::string fmt(double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back bit-identical
  return std::string(buf, r.ptr);
}

void append_vec(std::string& out, const Eigen::VectorXd& v, char sep) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (i) out.push_back(sep);
    out += fmt(v(i));
  }
}

// Same D for every record of one hand: a short or long joint vector is a broken file, not a new hand.
struct JointCounts {
  std::map<std::string, std::pair<Eigen::Index, size_t>> seen;  // hand → (D, first line)
  void check(const GraspRecord& r, size_t line, const std::string& where) {
    auto [it, fresh] = seen.emplace(r.hand, std::make_pair(r.q.size(), line));
    if (!fresh && it->second.first != r.q.size())
      fail_input(where, "hand '" + r.hand + "' has " + std::to_string(r.q.size()) + " joints here but " +
                            std::to_string(it->second.first) + " on line " + std::to_string(it->second.second));
  }
};

Eigen::Isometry3d pose_from(const Eigen::Vector3d& t, Eigen::Vector4d wxyz, const std::string& where) {
  double n = wxyz.norm();
  if (std::fabs(n - 1.0) > kQuatTol)
    fail_input(where, "quaternion (w, x, y, z) has norm " + fmt(n) + ", not 1 (tolerance " + fmt(kQuatTol) + ")");
  wxyz /= n;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(wxyz(0), wxyz(1), wxyz(2), wxyz(3)).toRotationMatrix();
  T.translation() = t;
  return T;
}

Eigen::Vector4d quat_wxyz(const Eigen::Isometry3d& T) {
  Eigen::Quaterniond q(T.linear());
  if (q.w() < 0) q.coeffs() *= -1;  // canonical hemisphere: same rotation, stable text
  return {q.w(), q.x(), q.y(), q.z()};
}

void check_records(const std::vector<GraspRecord>& records, const fs::path& path) {
  for (size_t i = 0; i < records.size(); ++i) validate(records[i], path.string() + ": record " + std::to_string(i));
}

// ---------- CSV ----------

const std::vector<std::string> kPoseCols = {"hand", "object", "tx", "ty", "tz", "qw", "qx", "qy", "qz", "q"};
const std::vector<std::string> kDroCols = {"hand", "object", "dro_q"};
const std::vector<std::string> kOptCols = {"method", "seed", "score"};

double parse_double(std::string_view s, const std::string& where) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.remove_suffix(1);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double v = 0;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec == std::errc::invalid_argument || r.ptr != s.data() + s.size())
    fail_input(where, "not a number: '" + std::string(s) + "'");
  // Out of range leaves v untouched: strtod tells overflow (refused) from underflow (a value that is 0 here).
  if (r.ec == std::errc::result_out_of_range && std::fabs(std::strtod(std::string(s).c_str(), nullptr)) > 1)
    fail_input(where, "number out of range: '" + std::string(s) + "'");
  if (!std::isfinite(v)) fail_input(where, "NaN/Inf value '" + std::string(s) + "'");
  return v;
}

// Physically absurd magnitudes are refused where they are read, so the message names the column (and value): a wrist
// coordinate beyond kMaxWristDistance, a joint (or a D(R,O) Euler angle) beyond kMaxJointValue.
void check_wrist_coordinate(double v, const std::string& where) {
  if (std::fabs(v) > kMaxWristDistance)
    fail_input(where, strprintf("wrist coordinate %g m (more than %g m from the object's origin: not a grasp)", v, kMaxWristDistance));
}
void check_joint_value(double v, const std::string& where) {
  if (std::fabs(v) > kMaxJointValue) fail_input(where, strprintf("%g is beyond +-%g (not a joint value or angle)", v, kMaxJointValue));
}
// dro_q = [tx, ty, tz, roll, pitch, yaw, joints...]; `at(i)` names value i.
template <class Where> void check_dro_q(const Eigen::VectorXd& v, Where at) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (i < 3) check_wrist_coordinate(v(i), at(i));
    else check_joint_value(v(i), at(i));
  }
}

Eigen::VectorXd parse_list(std::string_view s, const std::string& where) {
  std::vector<double> v;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && s[i] == ' ') ++i;
    if (i >= s.size()) break;
    size_t j = s.find(' ', i);
    if (j == std::string_view::npos) j = s.size();
    v.push_back(parse_double(s.substr(i, j - i), where + " (value " + std::to_string(v.size()) + ")"));
    i = j;
  }
  return Eigen::Map<Eigen::VectorXd>(v.data(), Eigen::Index(v.size()));
}

std::vector<std::string_view> split(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (true) {
    size_t j = line.find(sep, i);
    out.push_back(line.substr(i, j == std::string_view::npos ? std::string_view::npos : j - i));
    if (j == std::string_view::npos) break;
    i = j + 1;
  }
  return out;
}

void check_line_length(std::string_view line, const std::string& where) {
  if (line.size() > kMaxLineBytes)
    fail_input(where, "line of " + std::to_string(line.size()) + " bytes, beyond the limit of " +
                          std::to_string(kMaxLineBytes) + " (1 MiB)");
}

std::string trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return std::string(s);
}

}  // namespace

std::vector<GraspRecord> parse_csv(std::string_view text, const std::string& where) {
  std::vector<std::string_view> lines = split(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();
  if (lines.empty()) fail_input(where, "empty file (expected a CSV header)");
  for (size_t ln = 0; ln < lines.size(); ++ln) check_line_length(lines[ln], where + ":" + std::to_string(ln + 1));
  // Header: a known layout, each column once, nothing unknown.
  std::vector<std::string> cols;
  for (auto c : split(lines[0], ',')) cols.push_back(trim(c));
  std::map<std::string, size_t> at;
  for (size_t i = 0; i < cols.size(); ++i) {
    std::string here = where + ":1:" + std::to_string(i + 1);
    bool known = false;
    for (auto* set : {&kPoseCols, &kDroCols, &kOptCols})
      for (auto& k : *set) known = known || k == cols[i];
    if (!known) fail_input(here, "unknown column '" + cols[i] + "'");
    if (!at.emplace(cols[i], i).second) fail_input(here, "column '" + cols[i] + "' appears twice");
  }
  bool dro = at.count("dro_q") > 0;
  const auto& need = dro ? kDroCols : kPoseCols;
  for (auto& k : need)
    if (!at.count(k)) fail_input(where + ":1", std::string("missing column '") + k + "' (" + (dro ? "D(R,O)" : "pose") + " layout)");
  for (auto& k : dro ? kPoseCols : kDroCols)
    if (at.count(k) && k != "hand" && k != "object") fail_input(where + ":1", "column '" + k + "' mixes the pose and D(R,O) layouts");

  std::vector<GraspRecord> out;
  JointCounts counts;
  for (size_t ln = 1; ln < lines.size(); ++ln) {
    std::string_view line = lines[ln];
    if (trim(line).empty()) continue;
    std::string lw = where + ":" + std::to_string(ln + 1);
    auto cells = split(line, ',');
    if (cells.size() != cols.size())
      fail_input(lw, "has " + std::to_string(cells.size()) + " columns, the header has " + std::to_string(cols.size()));
    auto cell = [&](const std::string& name) { return cells[at.at(name)]; };
    auto cw = [&](const std::string& name) { return lw + ":" + std::to_string(at.at(name) + 1) + ": column '" + name + "'"; };
    GraspRecord r;
    r.hand = trim(cell("hand"));
    r.object = trim(cell("object"));
    if (r.hand.empty()) fail_input(cw("hand"), "empty hand name");
    if (r.object.empty()) fail_input(cw("object"), "empty object name");
    if (dro) {
      Eigen::VectorXd v = parse_list(cell("dro_q"), cw("dro_q"));
      if (v.size() < 6) fail_input(cw("dro_q"), "needs at least 6 values (t, euler), got " + std::to_string(v.size()));
      check_dro_q(v, [&](Eigen::Index i) { return cw("dro_q") + " (value " + std::to_string(i) + ")"; });
      set_from_dro_q(r, v);
    } else {
      Eigen::Vector3d t;
      Eigen::Vector4d qu;
      const char* tn[] = {"tx", "ty", "tz"};
      const char* qn[] = {"qw", "qx", "qy", "qz"};
      for (int i = 0; i < 3; ++i) {
        t(i) = parse_double(cell(tn[i]), cw(tn[i]));
        check_wrist_coordinate(t(i), cw(tn[i]));
      }
      for (int i = 0; i < 4; ++i) qu(i) = parse_double(cell(qn[i]), cw(qn[i]));
      r.T_w = pose_from(t, qu, cw("qw") + ".." + "qz");
      r.q = parse_list(cell("q"), cw("q"));
      for (Eigen::Index i = 0; i < r.q.size(); ++i) check_joint_value(r.q(i), cw("q") + " (value " + std::to_string(i) + ")");
    }
    if (at.count("method")) r.method = trim(cell("method"));
    if (at.count("seed") && !trim(cell("seed")).empty()) {
      std::string s = trim(cell("seed"));
      int64_t v = 0;
      auto res = std::from_chars(s.data(), s.data() + s.size(), v);
      if (res.ec != std::errc() || res.ptr != s.data() + s.size()) fail_input(cw("seed"), "not an integer: '" + s + "'");
      r.seed = v;
    }
    if (at.count("score") && !trim(cell("score")).empty()) r.score = parse_double(cell("score"), cw("score"));
    validate(r, lw);
    counts.check(r, ln + 1, lw);
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<GraspRecord> read_csv(const fs::path& path) { return parse_csv(read_file(path), path.string()); }

void write_csv(const fs::path& path, const std::vector<GraspRecord>& records, Layout layout) {
  check_records(records, path);
  if (layout == Layout::Pose) require_hand_layout(records, path.string());
  std::string out = layout == Layout::Dro ? "hand,object,dro_q,method,seed,score\n"
                                          : "hand,object,tx,ty,tz,qw,qx,qy,qz,q,method,seed,score\n";
  for (auto& r : records) {
    out += r.hand + "," + r.object + ",";
    if (layout == Layout::Dro) {
      append_vec(out, to_dro_q(r), ' ');
    } else {
      append_vec(out, r.T_w.translation(), ',');
      out += ",";
      append_vec(out, quat_wxyz(r.T_w), ',');
      out += ",";
      append_vec(out, r.q, ' ');
    }
    out += "," + r.method + "," + (r.seed ? std::to_string(*r.seed) : "") + "," + (r.score ? fmt(*r.score) : "") + "\n";
  }
  write_file_atomic(path, out);
}

// ---------- JSON Lines ----------

std::vector<GraspRecord> parse_jsonl(std::string_view text, const std::string& where) {
  std::vector<GraspRecord> out;
  JointCounts counts;
  size_t ln = 0, start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++ln;
    std::string lw = where + ":" + std::to_string(ln);
    check_line_length(line, lw);
    if (trim(line).empty()) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {  // parse errors and number overflow (1e999)
      fail_input(lw, std::string("invalid JSON (") + e.what() + ")");
    }
    if (!j.is_object()) fail_input(lw, "expected a JSON object");
    auto kw = [&](const std::string& k) { return lw + ":" + k; };
    for (auto& [k, v] : j.items()) {
      static const char* known[] = {"hand", "object", "t", "quat_wxyz", "q", "dro_q", "method", "seed", "score"};
      bool ok = false;
      for (auto* n : known) ok = ok || k == n;
      if (!ok) fail_input(kw(k), "unknown key '" + k + "'");
    }
    auto str = [&](const char* k) -> std::string {
      if (!j.contains(k)) fail_input(lw, std::string("missing key '") + k + "'");
      if (!j[k].is_string()) fail_input(kw(k), "expected a string");
      return j[k].get<std::string>();
    };
    auto nums = [&](const char* k, long n) -> Eigen::VectorXd {
      if (!j.contains(k)) fail_input(lw, std::string("missing key '") + k + "'");
      const auto& a = j[k];
      if (!a.is_array()) fail_input(kw(k), "expected an array of numbers");
      if (n >= 0 && long(a.size()) != n)
        fail_input(kw(k), "expected " + std::to_string(n) + " numbers, got " + std::to_string(a.size()));
      Eigen::VectorXd v(Eigen::Index(a.size()));
      for (size_t i = 0; i < a.size(); ++i) {
        if (!a[i].is_number()) fail_input(kw(k) + "[" + std::to_string(i) + "]", "not a number");
        v(Eigen::Index(i)) = a[i].get<double>();
        if (!std::isfinite(v(Eigen::Index(i)))) fail_input(kw(k) + "[" + std::to_string(i) + "]", "NaN/Inf value");
      }
      return v;
    };
    GraspRecord r;
    r.hand = str("hand");
    r.object = str("object");
    bool dro = j.contains("dro_q");
    if (dro && (j.contains("t") || j.contains("quat_wxyz") || j.contains("q")))
      fail_input(lw, "'dro_q' together with 't'/'quat_wxyz'/'q' mixes the two layouts");
    if (dro) {
      Eigen::VectorXd v = nums("dro_q", -1);
      if (v.size() < 6) fail_input(kw("dro_q"), "needs at least 6 values (t, euler), got " + std::to_string(v.size()));
      check_dro_q(v, [&](Eigen::Index i) { return kw("dro_q") + "[" + std::to_string(i) + "]"; });
      set_from_dro_q(r, v);
    } else {
      Eigen::Vector3d t = nums("t", 3);
      for (int i = 0; i < 3; ++i) check_wrist_coordinate(t(i), kw("t") + "[" + std::to_string(i) + "]");
      Eigen::Vector4d qu = nums("quat_wxyz", 4);
      r.T_w = pose_from(t, qu, kw("quat_wxyz"));
      r.q = nums("q", -1);
      for (Eigen::Index i = 0; i < r.q.size(); ++i) check_joint_value(r.q(i), kw("q") + "[" + std::to_string(i) + "]");
    }
    if (j.contains("method")) r.method = str("method");
    if (j.contains("seed")) {
      if (!j["seed"].is_number_integer()) fail_input(kw("seed"), "expected an integer");
      r.seed = j["seed"].get<int64_t>();
    }
    if (j.contains("score")) {
      if (!j["score"].is_number()) fail_input(kw("score"), "expected a number");
      r.score = j["score"].get<double>();
    }
    validate(r, lw);
    counts.check(r, ln, lw);
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<GraspRecord> read_jsonl(const fs::path& path) { return parse_jsonl(read_file(path), path.string()); }

void write_jsonl(const fs::path& path, const std::vector<GraspRecord>& records, Layout layout) {
  check_records(records, path);
  if (layout == Layout::Pose) require_hand_layout(records, path.string());
  std::string out;
  auto arr = [](const Eigen::VectorXd& v) {
    std::string s = "[";
    append_vec(s, v, ',');
    return s + "]";
  };
  for (auto& r : records) {
    // Hand-formatted (not json::dump) so numbers use the shortest round-trip text and keys keep this order.
    out += "{\"hand\":" + nlohmann::json(r.hand).dump() + ",\"object\":" + nlohmann::json(r.object).dump();
    if (layout == Layout::Dro) {
      out += ",\"dro_q\":" + arr(to_dro_q(r));
    } else {
      out += ",\"t\":" + arr(r.T_w.translation()) + ",\"quat_wxyz\":" + arr(quat_wxyz(r.T_w)) + ",\"q\":" + arr(r.q);
    }
    if (!r.method.empty()) out += ",\"method\":" + nlohmann::json(r.method).dump();
    if (r.seed) out += ",\"seed\":" + std::to_string(*r.seed);
    if (r.score) out += ",\"score\":" + fmt(*r.score);
    out += "}\n";
  }
  write_file_atomic(path, out);
}

// ---------- dispatch ----------

std::vector<GraspRecord> read_grasps(const fs::path& path) { return parse_grasps(read_file(path), path); }

std::vector<GraspRecord> parse_grasps(std::string_view bytes, const fs::path& path) {
  const std::string ext = path.extension().string(), where = path.string();
  if (ext == ".csv") return parse_csv(bytes, where);
  if (ext == ".jsonl") return parse_jsonl(bytes, where);
  if (ext == ".fgs") return decode_grasp_set(bytes, where).records;
  if (ext == ".pt") return cmap_from_value(pt::load_bytes(bytes, where), where).records;
  fail_input(where, "unknown grasp file type '" + ext + "' (expected .csv, .jsonl, .fgs or .pt)");
}

void write_grasps(const fs::path& path, const std::vector<GraspRecord>& records) {
  std::string ext = path.extension().string();
  if (ext == ".csv") return write_csv(path, records);
  if (ext == ".jsonl") return write_jsonl(path, records);
  if (ext == ".fgs") return write_grasp_set(path, records, {});
  if (ext == ".pt") return write_cmap_dataset(path, records);
  fail_input(path.string(), "unknown grasp file type '" + ext + "' (expected .csv, .jsonl, .fgs or .pt)");
}

}  // namespace funco::grasps
