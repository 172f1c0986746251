#pragma once
// Picture of a functional hand: links coloured by digit, interaction regions as dots, part frames as
// forward (red), closing (green) and lateral (blue) axes; a palm view and a side view side by side.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "models/hand/functional.hpp"

namespace funco {

cv::Mat render_functional_hand(const HandModel& m, const FunctionalHand& fh, const Eigen::VectorXd& q,
                               int view_size = 480);

// Each link's colour in the pictures of a hand (BGR): its part's digit, the wrist part grey, links of no part light
// grey. Shared by the renders and the glTF export, so a hand looks the same in both.
std::vector<cv::Scalar> link_colours(const HandModel& m, const FunctionalHand& fh);

// The URDF's link frames at q, before any annotation exists: links grey, every link's x (red), y (green) and z
// (blue) axes at its origin, labelled with its index (the numbers `funco annotate --frames` prints); views from
// the root frame's +x, +y and +z.
cv::Mat render_link_frames(const HandModel& m, const Eigen::VectorXd& q, int view_size = 480);

}  // namespace funco
