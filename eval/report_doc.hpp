#pragma once
// The pieces every report page is written with (`funco report`, `funco paper`): a table and a document built once
// and printed both as Markdown and as self-contained HTML (inline CSS), plus the number formats they share.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "eval/report.hpp"

namespace funco::eval::doc {

// "–" for a missing (non-finite) value.
inline std::string f1(double v, const char* f = "%.1f") {
  if (!std::isfinite(v)) return "–";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
inline std::string pct(double rate) { return f1(100 * rate); }
inline std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : c == '"' ? "&quot;" : std::string(1, c);
  return o;
}

struct Table {
  std::vector<std::string> head;
  std::vector<std::vector<std::string>> rows;
  std::string md() const {
    std::ostringstream o;
    o << "|";
    for (auto& h : head) o << " " << h << " |";
    o << "\n|";
    for (size_t i = 0; i < head.size(); ++i) o << (i ? " ---: |" : " --- |");
    o << "\n";
    for (auto& r : rows) {
      o << "|";
      for (auto& c : r) o << " " << c << " |";
      o << "\n";
    }
    return o.str();
  }
  std::string html() const {
    std::ostringstream o;
    o << "<table><thead><tr>";
    for (auto& h : head) o << "<th>" << esc(h) << "</th>";
    o << "</tr></thead><tbody>\n";
    for (auto& r : rows) {
      o << "<tr>";
      for (size_t i = 0; i < r.size(); ++i) o << (i ? "<td>" : "<td class=\"l\">") << esc(r[i]) << "</td>";
      o << "</tr>\n";
    }
    o << "</tbody></table>\n";
    return o.str();
  }
};

inline const char* kCss =
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222;line-height:1.4}"
    "table{border-collapse:collapse;margin:0.5em 0 1.5em}th,td{border:1px solid #bbb;padding:3px 8px;text-align:right}"
    "th{background:#eee}td.l{text-align:left}figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}"
    "figcaption{font-size:90%;color:#555}pre{background:#f6f6f6;padding:0.5em;overflow-x:auto}";

struct Doc {
  std::ostringstream md, html;
  void h(int level, const std::string& s) {
    md << std::string(size_t(level), '#') << " " << s << "\n\n";
    html << "<h" << level << ">" << esc(s) << "</h" << level << ">\n";
  }
  void p(const std::string& s) {
    md << s << "\n\n";
    html << "<p>" << esc(s) << "</p>\n";
  }
  void code(const std::string& s) {
    md << "```\n" << s << (s.empty() || s.back() == '\n' ? "" : "\n") << "```\n\n";
    html << "<pre>" << esc(s) << "</pre>\n";
  }
  void table(const Table& t) {
    md << t.md() << "\n";
    html << t.html();
  }
  void image(const ReportImage& im) {
    md << "![" << markdown_alt_text(im.caption) << "](" << im.file << ")\n\n";
    html << "<figure><img src=\"" << esc(im.file) << "\" alt=\"" << esc(im.caption) << "\"><figcaption>" << esc(im.caption)
         << "</figcaption></figure>\n";
  }
  // The whole HTML page.
  std::string page(const std::string& title) const {
    return "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + esc(title) + "</title><style>" + kCss +
           "</style></head><body>\n" + html.str() + "</body></html>\n";
  }
};

}  // namespace funco::eval::doc
