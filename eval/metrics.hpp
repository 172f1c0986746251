#pragma once
// Evaluation metrics of docs/design.md §9: success rates (per object, per hand, mean over hands), diversity of the
// successful grasps, displacement distribution.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "eval/simulator.hpp"
#include "models/geometry/pose.hpp"

namespace funco::eval {

struct Rate {
  size_t grasps = 0, successes = 0;
  double rate() const { return grasps ? double(successes) / double(grasps) : 0.0; }
};

struct SuccessSummary {
  std::map<std::pair<std::string, std::string>, Rate> per_hand_object;  // (hand, object)
  std::map<std::string, double> per_hand;    // mean over the hand's objects of the (hand, object) rates
  std::map<std::string, double> per_object;  // mean over the hands tried on the object
  double mean_over_hands = 0;                // the paper's headline number
};

// hand[i], object[i] name grasp i; results[i] its simulation. InputError when the sizes differ.
// Counts SimResult::success (held and valid); protocol_only counts SimResult::held, the paper's protocol alone
// ("protocol only, not physically valid" wherever it is shown).
SuccessSummary summarize_success(const std::vector<std::string>& hand, const std::vector<std::string>& object,
                                 const std::vector<SimResult>& results, bool protocol_only = false);

// Grasp state vector [wrist translation (m, 3), wrist rotation as an axis-angle vector (rad, 3), q].
Eigen::VectorXd grasp_state(const Pose& T_w, const Eigen::VectorXd& q);

// Diversity: sample standard deviation (n - 1) over the successful grasps of every grasp_state dimension,
// averaged over the dimensions (mixed state units: m, rad, joint units). NaN with fewer than 2 successes.
// All grasps must be of one hand (same q size): InputError otherwise.
double diversity(const std::vector<Pose>& T_w, const std::vector<Eigen::VectorXd>& q, const std::vector<SimResult>& results);

struct Quantiles {
  size_t n = 0;  // finite values
  double min = NAN, p10 = NAN, p25 = NAN, median = NAN, p75 = NAN, p90 = NAN, max = NAN;
};
// Linear-interpolation quantiles (type 7, numpy's default) of the finite values.
Quantiles quantiles(std::vector<double> values);
// Of the displacement of every grasp that ran to the end (finite displacement).
Quantiles displacement_quantiles(const std::vector<SimResult>& results);

// Depths at the grasp pose (SimResult::penetration), in mm, with the share of grasps at most 2 mm deep.
struct PenetrationStats {
  size_t n = 0;
  double mean = NAN, median = NAN, p90 = NAN, max = NAN, share_le_2mm = NAN;
};
PenetrationStats penetration_stats(const std::vector<SimResult>& results);

}  // namespace funco::eval
