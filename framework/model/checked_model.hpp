#pragma once
// A model plugin seen through checks: every evaluation's sizes and values are verified and a
// plugin's own exceptions are turned into ModelFault messages that name the plugin, where it was
// configured, and the point of evaluation. Every model the config loader creates is wrapped.
#include <memory>
#include <string>

#include "model/model.hpp"
#include "util/error.hpp"

namespace pcmpc::model {

/// A model evaluation failed: the plugin threw, or returned NaN/inf.
class ModelFault : public Error {
 public:
  using Error::Error;
};

class CheckedModel final : public Model {
 public:
  /// `origin` names the plugin and its place, e.g. "model plugin 'cs2-sine' (/system/model)".
  CheckedModel(std::shared_ptr<const Model> inner, std::string origin);
  Eigen::Index nx() const override { return nx_; }
  Eigen::Index nu() const override { return nu_; }
  std::string name() const override { return name_; }
  std::unique_ptr<ModelData> createData() const override;
  void calc(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override;
  void calcDiff(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override;
  JacobianKind jacobianKind() const override { return inner_->jacobianKind(); }
  std::optional<LinearStructure> structure() const override { return structure_; }
  double samplingTime() const override { return inner_->samplingTime(); }
  const Model& inner() const { return *inner_; }

 private:
  void evaluate(bool withJacobians, ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const;
  void check(const ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u, bool withJacobians) const;
  [[noreturn]] void fault(const std::string& what, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const;
  std::shared_ptr<const Model> inner_;
  std::string origin_, name_;
  Eigen::Index nx_, nu_;
  std::optional<LinearStructure> structure_;
};

}  // namespace pcmpc::model
