#pragma once
// Models written once as a template over the scalar type get exact Jacobians from Eigen's
// forward-mode AutoDiff. Derivative vectors have fixed size NX + NU, so nothing allocates.
//
//   struct Pendulum : AutoDiffModel<Pendulum, 2, 1> {
//     template <class S> void dynamics(const Eigen::Matrix<S,2,1>& x, const Eigen::Matrix<S,1,1>& u,
//                                      Eigen::Matrix<S,2,1>& xn) const { ... }
//   };
#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "model/model.hpp"
#include "util/shape.hpp"

namespace pcmpc::model {

/// Evaluates `dyn(xa, ua, out)` once in forward-mode AutoDiff at (x, u) and writes the value and the
/// Jacobians d out / d x, d out / d u. Shared by discrete and continuous-time AutoDiff models.
template <int NX, int NU, class Dynamics, class Value, class Fx, class Fu>
void autodiffEvaluate(const Dynamics& dyn, const Eigen::VectorXd& x, const Eigen::VectorXd& u, Value& value, Fx& fx, Fu& fu) {
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, NX + NU, 1>>;
  Eigen::Matrix<AD, NX, 1> xa;
  Eigen::Matrix<AD, NU, 1> ua;
  for (int i = 0; i < NX; ++i) xa(i) = AD(x(i), NX + NU, i);
  for (int i = 0; i < NU; ++i) ua(i) = AD(u(i), NX + NU, NX + i);
  Eigen::Matrix<AD, NX, 1> out;
  dyn(xa, ua, out);
  for (int i = 0; i < NX; ++i) {
    value(i) = out(i).value();
    const auto& g = out(i).derivatives();
    for (int j = 0; j < NX; ++j) fx(i, j) = g.size() ? g(j) : 0.0;
    for (int j = 0; j < NU; ++j) fu(i, j) = g.size() ? g(NX + j) : 0.0;
  }
}

template <class Derived, int NX, int NU>
class AutoDiffModel : public Model {
 public:
  using Deriv = Eigen::Matrix<double, NX + NU, 1>;
  using AD = Eigen::AutoDiffScalar<Deriv>;

  Eigen::Index nx() const override { return NX; }
  Eigen::Index nu() const override { return NU; }
  JacobianKind jacobianKind() const override { return JacobianKind::AutoDiff; }

  void calc(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override {
    requireSize(x, NX, name() + ": state");
    requireSize(u, NU, name() + ": input");
    const Eigen::Matrix<double, NX, 1> xs = x;
    const Eigen::Matrix<double, NU, 1> us = u;
    Eigen::Matrix<double, NX, 1> xn;
    self().dynamics(xs, us, xn);
    d.xnext = xn;
  }

  void calcDiff(ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override {
    requireSize(x, NX, name() + ": state");
    requireSize(u, NU, name() + ": input");
    autodiffEvaluate<NX, NU>([this](const auto& xa, const auto& ua, auto& out) { self().dynamics(xa, ua, out); }, x, u,
                             d.xnext, d.Fx, d.Fu);
  }

 private:
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

}  // namespace pcmpc::model
