#include "models/hand/ik.hpp"

#include <cmath>

namespace funco {

IkSolver::IkSolver(const HandModel& m, const FunctionalHand& fh, IkOptions opt)
    : m_(m), fh_(fh), opt_(opt), ws_(m) {
  const int rows = 3 * int(fh.parts.size()) + m.dof(), cols = 6 + m.dof();
  r_.resize(rows), r_saved_.resize(rows), g_.resize(cols), delta_.resize(cols), q_trial_.resize(m.dof());
  J_.resize(rows, cols), JtJ_.resize(cols, cols), A_.resize(cols, cols), Jpoint_.resize(3, cols);
  llt_ = Eigen::LLT<Eigen::MatrixXd>(cols);
  result_.q.resize(m.dof());
  trial_.q.resize(m.dof());
  q_start_.resize(m.dof());
}

// Fills r_ (and J_ when asked) at (T, q); returns the cost ½|r|².
double IkSolver::evaluate(const Pose& T, const Eigen::VectorXd& q, bool jacobian) {
  forward_kinematics(m_, T, q, ws_);
  const auto& targets = *targets_;
  const auto& weights = *weights_;
  int row = 0;
  for (size_t i = 0; i < fh_.parts.size(); ++i, row += 3) {
    const FunctionalPart& p = fh_.parts[i];
    Eigen::Vector3d x = ws_.link[p.frame_link] * p.local.t;
    double w = weights[i];
    r_.segment<3>(row) = w * (x - targets[i]);
    if (jacobian) {
      point_jacobian(m_, ws_, p.frame_link, x, Jpoint_);
      J_.middleRows<3>(row) = w * Jpoint_;
    }
  }
  if (jacobian) J_.bottomRows(m_.dof()).setZero();
  for (int d = 0; d < m_.dof(); ++d) {
    double over = q[d] > m_.upper[d] ? q[d] - m_.upper[d] : q[d] < m_.lower[d] ? q[d] - m_.lower[d] : 0.0;
    r_[row + d] = opt_.limit_weight * over;
    if (jacobian && over != 0) J_(row + d, 6 + d) = opt_.limit_weight;
  }
  return 0.5 * r_.squaredNorm();
}

const IkResult& IkSolver::solve(const std::vector<Eigen::Vector3d>& targets, const std::vector<double>& weights,
                                const Pose& T_w0, const Eigen::VectorXd& q0) {
  targets_ = &targets;
  weights_ = &weights;
  run(T_w0, q0, result_);
  for (double f : {0.5, 0.25, 0.75}) {
    if (result_.rms_error <= opt_.restart_above) break;
    q_start_ = m_.lower + f * (m_.upper - m_.lower);
    run(result_.T_w, q_start_, trial_);
    if (trial_.rms_error < result_.rms_error) std::swap(result_, trial_);
  }
  return result_;
}

void IkSolver::run(const Pose& T_w0, const Eigen::VectorXd& q0, IkResult& result) {
  const auto& weights = *weights_;
  const auto& targets = *targets_;
  Pose T = T_w0;
  Eigen::VectorXd& q = result.q;
  q = q0;
  double cost = evaluate(T, q, true);
  double lambda = opt_.initial_lambda;
  int it = 0;
  for (; it < opt_.max_iterations; ++it) {
    JtJ_.noalias() = J_.transpose() * J_;
    g_.noalias() = J_.transpose() * r_;
    A_ = JtJ_;
    A_.diagonal() += lambda * (JtJ_.diagonal().array() + 1e-9).matrix();
    llt_.compute(A_);
    delta_ = -llt_.solve(g_);
    double predicted = -(g_.dot(delta_) + 0.5 * delta_.dot(JtJ_ * delta_));
    // Trial step: the wrist moves as (exp(δω), δt) * T, matching point_jacobian's perturbation model.
    Eigen::Vector3d w = delta_.segment<3>(3);
    Eigen::Matrix3d Rw = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                      : Eigen::Matrix3d::Identity();
    Pose T_trial{Rw * T.R, Rw * T.t + delta_.head<3>()};
    q_trial_ = q + delta_.tail(m_.dof());
    r_saved_ = r_;
    double trial = evaluate(T_trial, q_trial_, false);
    double rho = predicted > 0 ? (cost - trial) / predicted : -1;
    if (rho > 0) {
      bool converged = cost - trial < opt_.tolerance;
      T = T_trial;
      q = q_trial_;
      cost = evaluate(T, q, true);
      lambda = std::max(lambda * std::max(1.0 / 3.0, 1 - std::pow(2 * rho - 1, 3)), 1e-12);
      if (converged) break;
    } else {
      r_ = r_saved_;  // restore the residual of the accepted point (J_ is still valid)
      lambda *= 4;
      if (lambda > 1e12) break;
    }
  }
  result.T_w = T;
  result.iterations = it;
  // Unweighted RMS over the weighted parts.
  forward_kinematics(m_, T, q, ws_);
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < fh_.parts.size(); ++i)
    if (weights[i] > 0) {
      sum += (ws_.link[fh_.parts[i].frame_link] * fh_.parts[i].local.t - targets[i]).squaredNorm();
      ++n;
    }
  result.rms_error = n ? std::sqrt(sum / n) : 0;
}

}  // namespace funco
