#pragma once
// Discrete-time models x+ = f(x, u). A Model holds parameters and is immutable; a ModelData
// holds the preallocated workspace one evaluation writes into (Crocoddyl's model/data split),
// so evaluating in a solve loop does not allocate.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>

#include "plugin/family.hpp"

namespace pcmpc::model {

enum class JacobianKind { Analytic, AutoDiff, FiniteDifference };
const char* toString(JacobianKind k);

struct ModelData {
  explicit ModelData(Eigen::Index nx, Eigen::Index nu)
      : xnext(Eigen::VectorXd::Zero(nx)), Fx(Eigen::MatrixXd::Zero(nx, nx)), Fu(Eigen::MatrixXd::Zero(nx, nu)),
        xtmp(nx), utmp(nu), ftmp(nx) {}
  virtual ~ModelData() = default;
  Eigen::VectorXd xnext;  ///< f(x, u)
  Eigen::MatrixXd Fx;     ///< df/dx
  Eigen::MatrixXd Fu;     ///< df/du
  Eigen::VectorXd xtmp, utmp, ftmp;  ///< scratch for finite differences
};

/// Optional structure x+ = A x + g(x) + B u (paper eq. system, without w).
struct LinearStructure {
  Eigen::MatrixXd A, B;
  bool linear = false;  ///< g == 0
};

class Model {
 public:
  static constexpr plugin::Family kPluginFamily = plugin::Family::Model;
  virtual ~Model() = default;
  virtual Eigen::Index nx() const = 0;
  virtual Eigen::Index nu() const = 0;
  virtual std::string name() const = 0;

  virtual std::unique_ptr<ModelData> createData() const { return std::make_unique<ModelData>(nx(), nu()); }
  /// d.xnext = f(x, u).
  virtual void calc(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const = 0;
  /// d.xnext, d.Fx, d.Fu at (x, u). Default: central finite differences (documented fallback).
  virtual void calcDiff(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const;
  virtual JacobianKind jacobianKind() const { return JacobianKind::FiniteDifference; }
  virtual std::optional<LinearStructure> structure() const { return std::nullopt; }
  /// Sampling time in seconds (1 when the model is discrete by nature).
  virtual double samplingTime() const { return 1.0; }

  /// Convenience (allocates): f(x, u).
  Eigen::VectorXd step(const Eigen::VectorXd& x, const Eigen::VectorXd& u) const;
  /// Convenience (allocates): (A, B) = (df/dx, df/du) at (x, u).
  std::pair<Eigen::MatrixXd, Eigen::MatrixXd> linearize(const Eigen::VectorXd& x, const Eigen::VectorXd& u) const;

 protected:
  void finiteDifferences(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const;
};

/// g(x) = f(x, 0) - A x over samples of a box: max ||g(x)||_inf and the Lipschitz estimate
/// max ||g(x) - g(y)|| / ||x - y|| (infinity norms), sampled (a lower bound on the true values).
struct NonlinearityBound {
  Eigen::VectorXd maxAbs;  ///< per component
  double lipschitz = 0.0;
};
/// The model's Jacobians (calcDiff) against central differences of its step at `points` points
/// spread over the box |x_i| <= box_i, |u_j| <= 1 (a fixed pseudo-random sequence): the largest
/// |difference|_inf / (1 + |column|_inf) over every column. Below 1e-5 they agree (`pcmpc check-model`).
double jacobianDisagreement(const Model& m, const Eigen::VectorXd& box, int points = 20);

NonlinearityBound estimateNonlinearity(const Model& m, const Eigen::MatrixXd& A, const Eigen::VectorXd& lower,
                                       const Eigen::VectorXd& upper, int samplesPerAxis = 41);

/// A linear model x+ = A x + B u.
class LinearModel : public Model {
 public:
  LinearModel(Eigen::MatrixXd A, Eigen::MatrixXd B, std::string name = "linear", double Ts = 1.0);
  Eigen::Index nx() const override { return A_.rows(); }
  Eigen::Index nu() const override { return B_.cols(); }
  std::string name() const override { return name_; }
  void calc(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override;
  void calcDiff(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override;
  JacobianKind jacobianKind() const override { return JacobianKind::Analytic; }
  std::optional<LinearStructure> structure() const override { return LinearStructure{A_, B_, true}; }
  double samplingTime() const override { return Ts_; }
  const Eigen::MatrixXd& A() const { return A_; }
  const Eigen::MatrixXd& B() const { return B_; }

 private:
  Eigen::MatrixXd A_, B_;
  std::string name_;
  double Ts_;
};

}  // namespace pcmpc::model
