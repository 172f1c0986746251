#pragma once
// Picture of a functional hand: links coloured by digit, interaction regions as dots, part frames as
// forward (red), closing (green) and lateral (blue) axes; a palm view and a side view side by side.
#include <string>

#include <opencv2/core.hpp>

#include "models/hand/functional.hpp"

namespace funco {

cv::Mat render_functional_hand(const HandModel& m, const FunctionalHand& fh, const Eigen::VectorXd& q,
                               int view_size = 480);

}  // namespace funco
