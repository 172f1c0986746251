#pragma once
// Report plots drawn with OpenCV (no plotting library is available): grouped bars and overlaid histograms,
// with axes, tick labels, a title and a legend. White background, BGR 8-bit images.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace funco::eval {

// values[s][g]: the bar of series s (a method) in group g (a hand), in [0, 1] shown as percent.
// NaN values are drawn as "n/a" (no bar). InputError when the shapes disagree.
cv::Mat plot_grouped_bars(const std::vector<std::string>& groups, const std::vector<std::string>& series,
                          const std::vector<std::vector<double>>& values, const std::string& title,
                          const std::string& ylabel, int width = 900, int height = 480);

// One outline histogram per series of the finite values over [0, x_max] with `bins` bins (values above x_max
// counted in the last bin, labelled ">= x_max"); a dashed vertical line at `threshold` labelled threshold_label.
cv::Mat plot_histogram(const std::vector<std::vector<double>>& values, const std::vector<std::string>& series,
                       double x_max, int bins, double threshold, const std::string& threshold_label,
                       const std::string& title, const std::string& xlabel, int width = 900, int height = 480);

// Counts per bin as plot_histogram bins them (exposed for tests).
std::vector<size_t> histogram_counts(const std::vector<double>& values, double x_max, int bins);

}  // namespace funco::eval
