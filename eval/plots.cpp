#include "eval/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "models/render/canvas.hpp"
#include "pipeline/core/error.hpp"

namespace funco::eval {
namespace {

const cv::Scalar kInk{30, 30, 30}, kGrid{225, 225, 225};
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void text(cv::Mat& img, const std::string& s, int x, int y, double scale, const cv::Scalar& c = kInk, int thick = 1) {
  cv::putText(img, s, {x, y}, kFont, scale, c, thick, cv::LINE_AA);
}
int text_width(const std::string& s, double scale, int thick = 1) {
  int base = 0;
  return cv::getTextSize(s, kFont, scale, thick, &base).width;
}
void centered(cv::Mat& img, const std::string& s, int cx, int y, double scale, int thick = 1) {
  text(img, s, cx - text_width(s, scale, thick) / 2, y, scale, kInk, thick);
}
// Vertical text: drawn horizontally then rotated 90 degrees counter-clockwise.
void vertical_text(cv::Mat& img, const std::string& s, int x_center, int y_center, double scale) {
  int base = 0;
  cv::Size sz = cv::getTextSize(s, kFont, scale, 1, &base);
  cv::Mat tmp(sz.height + base + 4, sz.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  text(tmp, s, 2, sz.height + 2, scale);
  cv::Mat rot;
  cv::rotate(tmp, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
  int x0 = std::max(0, x_center - rot.cols / 2), y0 = std::max(0, y_center - rot.rows / 2);
  cv::Rect r(x0, y0, std::min(rot.cols, img.cols - x0), std::min(rot.rows, img.rows - y0));
  rot(cv::Rect(0, 0, r.width, r.height)).copyTo(img(r));
}
std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
// One-row legend centred under the title, above the plot area, so it never hides a bar or a line.
void legend(cv::Mat& img, const std::vector<std::string>& series, int y) {
  int total = 0;
  for (auto& s : series) total += 22 + text_width(s, 0.45) + 20;
  int x = std::max(4, (img.cols - total) / 2);
  for (size_t i = 0; i < series.size(); ++i) {
    cv::rectangle(img, {x, y - 11, 16, 12}, palette(int(i)), cv::FILLED);
    text(img, series[i], x + 22, y, 0.45);
    x += 22 + text_width(series[i], 0.45) + 20;
  }
}

}  // namespace

cv::Mat plot_grouped_bars(const std::vector<std::string>& groups, const std::vector<std::string>& series,
                          const std::vector<std::vector<double>>& values, const std::string& title,
                          const std::string& ylabel, int width, int height) {
  if (values.size() != series.size()) fail_input("plot_grouped_bars", "values has one row per series");
  for (auto& row : values)
    if (row.size() != groups.size()) fail_input("plot_grouped_bars", "each row has one value per group");
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int L = 70, R = width - 20, T = 66, B = height - 60;
  centered(img, title, width / 2, 26, 0.6, 1);
  vertical_text(img, ylabel, 18, (T + B) / 2, 0.5);
  for (int k = 0; k <= 10; k += 2) {  // y ticks every 20 %
    int y = B - (B - T) * k / 10;
    cv::line(img, {L, y}, {R, y}, kGrid, 1);
    std::string lab = std::to_string(k * 10);
    text(img, lab, L - 8 - text_width(lab, 0.42), y + 5, 0.42);
  }
  cv::line(img, {L, T}, {L, B}, kInk, 1);
  cv::line(img, {L, B}, {R, B}, kInk, 1);
  const int ng = std::max<int>(1, int(groups.size())), ns = std::max<int>(1, int(series.size()));
  const double gw = double(R - L) / ng, bw = gw * 0.8 / ns;
  for (int g = 0; g < int(groups.size()); ++g) {
    double x0 = L + g * gw + gw * 0.1;
    for (int s = 0; s < int(series.size()); ++s) {
      double v = values[size_t(s)][size_t(g)];
      int xa = int(x0 + s * bw), xb = int(x0 + (s + 1) * bw) - 1;
      if (!std::isfinite(v)) {
        centered(img, "n/a", (xa + xb) / 2, B - 4, 0.35);
        continue;
      }
      int y = B - int(std::lround((B - T) * std::clamp(v, 0.0, 1.0)));
      cv::rectangle(img, {xa, y}, {xb, B}, palette(s), cv::FILLED);
      if (bw >= 22) centered(img, fmt("%.0f", 100 * v), (xa + xb) / 2, y - 4, 0.35);
    }
    centered(img, groups[size_t(g)], int(L + (g + 0.5) * gw), B + 20, 0.45);
  }
  legend(img, series, 50);
  return img;
}

std::vector<size_t> histogram_counts(const std::vector<double>& values, double x_max, int bins) {
  std::vector<size_t> c(size_t(std::max(bins, 1)), 0);
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    int b = int(std::floor(std::max(v, 0.0) / x_max * bins));
    c[size_t(std::clamp(b, 0, bins - 1))]++;
  }
  return c;
}

cv::Mat plot_histogram(const std::vector<std::vector<double>>& values, const std::vector<std::string>& series,
                       double x_max, int bins, double threshold, const std::string& threshold_label,
                       const std::string& title, const std::string& xlabel, int width, int height) {
  if (values.size() != series.size()) fail_input("plot_histogram", "values has one list per series");
  if (!(x_max > 0) || bins < 1) fail_input("plot_histogram", "x_max must be > 0 and bins >= 1");
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int L = 70, R = width - 20, T = 66, B = height - 60;
  std::vector<std::vector<size_t>> counts;
  size_t top = 1;
  for (auto& v : values) {
    counts.push_back(histogram_counts(v, x_max, bins));
    for (size_t c : counts.back()) top = std::max(top, c);
  }
  // A round y range with at most ~6 ticks.
  size_t step = 1;
  while ((top + step - 1) / step > 6) step = step == 1 ? 2 : step == 2 ? 5 : step * 2;
  size_t ymax = ((top + step - 1) / step) * step;
  centered(img, title, width / 2, 26, 0.6, 1);
  vertical_text(img, "grasps", 18, (T + B) / 2, 0.5);
  for (size_t k = 0; k <= ymax; k += step) {
    int y = B - int((B - T) * double(k) / double(ymax));
    cv::line(img, {L, y}, {R, y}, kGrid, 1);
    std::string lab = std::to_string(k);
    text(img, lab, L - 8 - text_width(lab, 0.42), y + 5, 0.42);
  }
  auto xpix = [&](double x) { return int(L + (R - L) * x / x_max); };
  for (int k = 0; k <= 5; ++k) {  // x ticks
    double x = x_max * k / 5;
    cv::line(img, {xpix(x), B}, {xpix(x), B + 5}, kInk, 1);
    std::string lab = k == 5 ? ">=" + fmt("%g", x) : fmt("%g", x);
    centered(img, lab, xpix(x), B + 20, 0.42);
  }
  centered(img, xlabel, (L + R) / 2, B + 45, 0.5);
  for (size_t s = 0; s < counts.size(); ++s) {  // outlined step histograms so overlapping series stay visible
    cv::Scalar c = palette(int(s));
    int prev_y = B;
    for (int b = 0; b < bins; ++b) {
      int xa = xpix(x_max * b / bins), xb = xpix(x_max * (b + 1) / bins);
      int y = B - int((B - T) * double(counts[s][size_t(b)]) / double(ymax));
      cv::line(img, {xa, prev_y}, {xa, y}, c, 2);
      cv::line(img, {xa, y}, {xb, y}, c, 2);
      prev_y = y;
    }
    cv::line(img, {R, prev_y}, {R, B}, c, 2);
  }
  cv::line(img, {L, T}, {L, B}, kInk, 1);
  cv::line(img, {L, B}, {R, B}, kInk, 1);
  if (threshold > 0 && threshold < x_max) {
    int x = xpix(threshold);
    for (int y = T; y < B; y += 10) cv::line(img, {x, y}, {x, std::min(y + 5, B)}, cv::Scalar(0, 0, 200), 2);
    text(img, threshold_label, x + 5, T + 14, 0.45, cv::Scalar(0, 0, 200));
  }
  legend(img, series, 50);
  return img;
}

}  // namespace funco::eval
