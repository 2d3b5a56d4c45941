#include "model/checked_model.hpp"

#include <sstream>

namespace pcmpc::model {

using Eigen::VectorXd;

namespace {
std::string vec(const VectorXd& v) {
  std::ostringstream os;
  os.precision(6);
  os << "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v(i);
  os << "]";
  return os.str();
}
std::string shape(const Eigen::MatrixXd& m) { return std::to_string(m.rows()) + " x " + std::to_string(m.cols()); }
}  // namespace

CheckedModel::CheckedModel(std::shared_ptr<const Model> inner, std::string origin)
    : inner_(std::move(inner)), origin_(std::move(origin)) {
  try {
    name_ = inner_->name();
    nx_ = inner_->nx();
    nu_ = inner_->nu();
    structure_ = inner_->structure();
  } catch (const std::exception& e) {
    throw ModelFault(origin_ + ": describing the model threw: " + e.what());
  }
  if (nx_ < 1 || nu_ < 1)
    throw ShapeError(origin_ + ": the model reports nx = " + std::to_string(nx_) + ", nu = " + std::to_string(nu_) +
                     " (both must be at least 1)");
  if (structure_ && (structure_->A.rows() != nx_ || structure_->A.cols() != nx_ || structure_->B.rows() != nx_ ||
                     structure_->B.cols() != nu_))
    throw ShapeError(origin_ + ": structure() gives A " + shape(structure_->A) + " and B " + shape(structure_->B) +
                     ", expected " + std::to_string(nx_) + " x " + std::to_string(nx_) + " and " + std::to_string(nx_) + " x " +
                     std::to_string(nu_));
}

std::unique_ptr<ModelData> CheckedModel::createData() const {
  std::unique_ptr<ModelData> d;
  try {
    d = inner_->createData();
  } catch (const std::exception& e) {
    throw ModelFault(origin_ + ": createData threw: " + e.what());
  }
  if (!d) throw ModelFault(origin_ + ": createData returned no workspace");
  return d;
}

void CheckedModel::fault(const std::string& what, const VectorXd& x, const VectorXd& u) const {
  throw ModelFault(origin_ + ": " + what + " at x = " + vec(x) + ", u = " + vec(u));
}

void CheckedModel::check(const ModelData& d, const VectorXd& x, const VectorXd& u, bool withJacobians) const {
  if (d.xnext.size() != nx_)
    throw ShapeError(origin_ + ": returned f(x, u) with " + std::to_string(d.xnext.size()) + " entries, expected nx = " +
                     std::to_string(nx_) + " (at x = " + vec(x) + ", u = " + vec(u) + ")");
  if (!d.xnext.allFinite()) fault("returned a non-finite f(x, u) = " + vec(d.xnext), x, u);
  if (!withJacobians) return;
  if (d.Fx.rows() != nx_ || d.Fx.cols() != nx_ || d.Fu.rows() != nx_ || d.Fu.cols() != nu_)
    throw ShapeError(origin_ + ": returned Jacobians df/dx " + shape(d.Fx) + " and df/du " + shape(d.Fu) + ", expected " +
                     std::to_string(nx_) + " x " + std::to_string(nx_) + " and " + std::to_string(nx_) + " x " + std::to_string(nu_));
  if (!d.Fx.allFinite() || !d.Fu.allFinite()) fault("returned non-finite Jacobians", x, u);
}

void CheckedModel::evaluate(bool withJacobians, ModelData& d, const VectorXd& x, const VectorXd& u) const {
  const char* what = withJacobians ? "calcDiff" : "calc";
  try {
    if (withJacobians)
      inner_->calcDiff(d, x, u);
    else
      inner_->calc(d, x, u);
  } catch (const ModelFault&) {
    throw;
  } catch (const std::exception& e) {
    fault(std::string(what) + " threw '" + e.what() + "'", x, u);
  } catch (...) {
    fault(std::string(what) + " threw an unknown exception", x, u);
  }
  check(d, x, u, withJacobians);
}

void CheckedModel::calc(ModelData& d, const VectorXd& x, const VectorXd& u) const { evaluate(false, d, x, u); }

void CheckedModel::calcDiff(ModelData& d, const VectorXd& x, const VectorXd& u) const { evaluate(true, d, x, u); }

}  // namespace pcmpc::model
