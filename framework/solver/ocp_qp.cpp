#include "solver/ocp_qp.hpp"

#include <string>

#include "util/shape.hpp"

namespace pcmpc::solver {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

void checkShapes(const OcpQp& p) {
  if (p.stages.empty()) throw ShapeError("stage QP: no stages (N + 1 >= 1 are needed)");
  const int N = p.horizon();
  for (int i = 0; i <= N; ++i) {
    const OcpStage& s = p.stages[static_cast<size_t>(i)];
    const std::string at = "stage QP, stage " + std::to_string(i) + ": ";
    const Index nx = s.nx(), nu = s.nu(), nc = s.nc();
    requireShape(s.Q, nx, nx, at + "Q");
    requireShape(s.R, nu, nu, at + "R");
    if (nu || s.S.size()) requireShape(s.S, nu, nx, at + "S");
    requireSize(s.q, nx, at + "q");
    requireSize(s.r, nu, at + "r");
    if (nc || s.C.size()) requireShape(s.C, nc, nx, at + "C");
    if (nc && nu) requireShape(s.D, nc, nu, at + "D");
    if (i == N) {
      if (nu) throw ShapeError(at + "the last stage has no input, got " + std::to_string(nu));
      if (s.A.size() || s.B.size()) throw ShapeError(at + "the last stage has no dynamics");
      continue;
    }
    const Index nx1 = p.stages[static_cast<size_t>(i + 1)].nx();
    requireShape(s.A, nx1, nx, at + "A");
    if (nu || s.B.size()) requireShape(s.B, nx1, nu, at + "B");
    requireSize(s.b, nx1, at + "b");
  }
}

namespace {
std::vector<Index> offsets(const OcpQp& p, Index& total) {
  std::vector<Index> off;
  total = 0;
  for (const auto& s : p.stages) {
    off.push_back(total);
    total += s.nx() + s.nu();
  }
  return off;
}
}  // namespace

QpProblem toDense(const OcpQp& p) {
  checkShapes(p);
  Index nv = 0;
  const std::vector<Index> off = offsets(p, nv);
  Index neq = 0, nin = 0;
  for (size_t i = 0; i < p.stages.size(); ++i) {
    nin += p.stages[i].nc();
    if (i + 1 < p.stages.size()) neq += p.stages[i + 1].nx();
  }
  QpProblem d;
  d.H = MatrixXd::Zero(nv, nv);
  d.g = VectorXd::Zero(nv);
  d.Aeq = MatrixXd::Zero(neq, nv);
  d.beq = VectorXd::Zero(neq);
  d.Ain = MatrixXd::Zero(nin, nv);
  d.bin = VectorXd::Zero(nin);
  Index re = 0, ri = 0;
  for (size_t i = 0; i < p.stages.size(); ++i) {
    const OcpStage& s = p.stages[i];
    const Index o = off[i], nx = s.nx(), nu = s.nu(), nc = s.nc();
    d.H.block(o, o, nx, nx) = s.Q;
    if (nu) {
      d.H.block(o + nx, o + nx, nu, nu) = s.R;
      d.H.block(o + nx, o, nu, nx) = s.S;
      d.H.block(o, o + nx, nx, nu) = s.S.transpose();
      d.g.segment(o + nx, nu) = s.r;
    }
    d.g.segment(o, nx) = s.q;
    if (nc) {
      d.Ain.block(ri, o, nc, nx) = s.C;
      if (nu) d.Ain.block(ri, o + nx, nc, nu) = s.D;
      d.bin.segment(ri, nc) = s.d;
      ri += nc;
    }
    if (i + 1 == p.stages.size()) break;
    const Index nx1 = p.stages[i + 1].nx();
    d.Aeq.block(re, off[i + 1], nx1, nx1).setIdentity();
    d.Aeq.block(re, o, nx1, nx) = -s.A;
    if (nu) d.Aeq.block(re, o + nx, nx1, nu) = -s.B;
    d.beq.segment(re, nx1) = s.b;
    re += nx1;
  }
  return d;
}

VectorXd stack(const OcpQp& p, const OcpQpSolution& s) {
  Index nv = 0;
  const std::vector<Index> off = offsets(p, nv);
  VectorXd y(nv);
  for (size_t i = 0; i < p.stages.size(); ++i) {
    y.segment(off[i], p.stages[i].nx()) = s.x[i];
    if (p.stages[i].nu()) y.segment(off[i] + p.stages[i].nx(), p.stages[i].nu()) = s.u[i];
  }
  return y;
}

double objective(const OcpQp& p, const std::vector<VectorXd>& x, const std::vector<VectorXd>& u) {
  double f = 0.0;
  for (size_t i = 0; i < p.stages.size(); ++i) {
    const OcpStage& s = p.stages[i];
    f += 0.5 * x[i].dot(s.Q * x[i]) + s.q.dot(x[i]);
    if (s.nu()) f += 0.5 * u[i].dot(s.R * u[i]) + u[i].dot(s.S * x[i]) + s.r.dot(u[i]);
  }
  return f;
}

}  // namespace pcmpc::solver
