#pragma once
// The energy-gradient check shared by the synth tests: the analytic gradient Jᵀr of GraspEnergy against central
// differences over the wrist twist + joint step of apply_step.
#include <gtest/gtest.h>

#include "datasets/synth/energy.hpp"

namespace funco::test {

using synth::apply_step;
using synth::EnergyWorkspace;
using synth::GraspEnergy;

inline void expect_energy_gradient(const GraspEnergy& E, const Pose& T, const Eigen::VectorXd& q,
                                   EnergyWorkspace& ws, const Eigen::VectorXd& grad, double h = 1e-7,
                                   const std::vector<Overlap>* overlaps = nullptr) {
  const int N = E.dims();
  Eigen::VectorXd fd(N);
  for (int k = 0; k < N; ++k) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(N);
    d[k] = h;
    Pose Tp = T, Tm = T;
    Eigen::VectorXd qp = q, qm = q;
    apply_step(d, Tp, qp);
    apply_step(-d, Tm, qm);
    fd[k] = (E.evaluate(Tp, qp, ws, false, overlaps) - E.evaluate(Tm, qm, ws, false, overlaps)) / (2 * h);
  }
  double scale = std::max(1.0, grad.cwiseAbs().maxCoeff());
  EXPECT_LT((grad - fd).cwiseAbs().maxCoeff(), 2e-3 * scale) << "analytic " << grad.transpose() << "\nfd " << fd.transpose();
}

}  // namespace funco::test
