#pragma once
// Realisation (docs/design.md §11): Levenberg–Marquardt over (T_w, q) so that the parts' region centroids reach target
// positions, with soft hinge residuals at the joint limits. Sized once per hand; solve() does not allocate.
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "models/hand/functional.hpp"

namespace funco {

struct IkOptions {
  int max_iterations = 200;
  double limit_weight = 3.0;     // weight of the hinge residual per radian (or metre) beyond a limit
  double initial_lambda = 1e-3;  // LM damping, relative to diag(JᵀJ)
  double tolerance = 1e-12;      // stop when the cost improves less than this
  // Far from the start LM can settle in a local minimum (e.g. a spread joint turned the wrong way round):
  // above this RMS error the solve is repeated from the joint range's quarter, middle and three-quarter points
  // (wrist from the best result so far) and the best result is kept.
  double restart_above = 2e-3;
};

struct IkResult {
  Pose T_w;
  Eigen::VectorXd q;
  double rms_error = 0;  // unweighted RMS distance to the targets of the weighted parts (m)
  int iterations = 0;
};

class IkSolver {
 public:
  IkSolver(const HandModel& m, const FunctionalHand& fh, IkOptions opt = {});

  // targets[i] / weights[i] per part of fh (weight 0 ignores the part); start from (T_w0, q0).
  const IkResult& solve(const std::vector<Eigen::Vector3d>& targets, const std::vector<double>& weights,
                        const Pose& T_w0, const Eigen::VectorXd& q0);

 private:
  double evaluate(const Pose& T, const Eigen::VectorXd& q, bool jacobian);
  void run(const Pose& T_w0, const Eigen::VectorXd& q0, IkResult& out);

  const HandModel& m_;
  const FunctionalHand& fh_;
  IkOptions opt_;
  FkWorkspace ws_;
  const std::vector<Eigen::Vector3d>* targets_ = nullptr;
  const std::vector<double>* weights_ = nullptr;
  Eigen::VectorXd r_, r_saved_, g_, delta_, q_trial_;
  Eigen::MatrixXd J_, JtJ_, A_, Jpoint_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  IkResult result_, trial_;
  Eigen::VectorXd q_start_;
};

}  // namespace funco
