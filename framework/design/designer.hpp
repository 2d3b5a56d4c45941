#pragma once
// Design of tube MPCs and Parent-Child stacks from typed choices (design/choices.hpp): the LQR
// gains, each level's tube and its certificate, the tightened state and input sets, the terminal
// sets and costs, the compensation check, the hand-over check (paper eq. EP_stability) and ray
// shooting along x0. Errors are pcmpc::ConfigError at the choice's pointer.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "design/choices.hpp"
#include "design/report.hpp"
#include "hierarchy/stack.hpp"
#include "sets/controllable.hpp"

namespace pcmpc::design {

/// Linear prediction model (A, B) of a model: its structure, else its linearisation at (r, v).
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> predictionModel(const model::Model& m, const Eigen::VectorXd& r,
                                                            const Eigen::VectorXd& v);

/// The steady input at `target`: (A - I) r + B v = 0 in least squares on the prediction model,
/// checked on the model itself (ConfigError at `pointer` when no input keeps the target).
Eigen::VectorXd steadyInput(const model::Model& m, const Eigen::VectorXd& target, const std::string& pointer);

/// ConfigError at `pointer` unless A + B K is Schur (pcmpc's convention: u = v + K (x - z)).
void checkStabilising(const Eigen::MatrixXd& K, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const std::string& what,
                      const std::string& pointer);

/// The start-up rules between the levels of a stack (paper section on the update periods and
/// DESIGN section 8 for asynchronous Parents): M_parent < N_parent - N_child, nested update
/// periods, the async restrictions and the re-solve trigger. ConfigError at the offending pointer.
void checkStack(const ControllerChoice& c);

/// The MPC problem of a linear level as a top level (its horizon, blocking, tightened sets and
/// terminal set; with `withTube` the initial-state set x in z_0 (+) E), for ray shooting.
sets::LinearMpcSpec mpcSpec(const hierarchy::LevelSpec& s, bool withTube);

/// paper eq. (EP_stability): r_up (+) E_up inside the controllable set of `next` (the controller
/// that takes over when level `up` is dropped), with next's horizon, sets and terminal set: one
/// ray-shooting LP per vertex of E_up.
EpStability epStability(const hierarchy::LevelSpec& up, const hierarchy::LevelSpec& next);

/// A designed controller and what its design found.
struct ControllerDesign {
  std::string name;
  std::unique_ptr<hierarchy::StackController> controller;
  ControllerReport report;
};

class Designer {
 public:
  /// `x0`: the start state whose direction the feasible-region check follows (ray shooting).
  Designer(System system, Eigen::VectorXd x0);
  ~Designer();
  Designer(const Designer&) = delete;
  Designer& operator=(const Designer&) = delete;

  /// Designs the controller (its levels Child first, the secondary, the start-up checks). The
  /// choice's specs move into the controller. Tubes with the same design inputs are designed once
  /// per Designer (a Child's tube is shared by the secondary and a TMPC with the same gain).
  ControllerDesign design(ControllerChoice& c);

  /// Warnings of the designs so far (uncertified tubes, hand-over checks not shown, ...).
  const std::vector<std::string>& warnings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Throws pcmpc::Error when x0 lies outside the feasible region of every controller whose region
/// is known (ControllerReport::ray); the message says how far outside x0 is for each. Controllers
/// with an unknown region (nonlinear top level) make the check pass. Returns one warning per
/// controller that cannot start from x0.
std::vector<std::string> checkInitialState(const std::vector<const ControllerReport*>& reports, const Eigen::VectorXd& x0);

}  // namespace pcmpc::design
