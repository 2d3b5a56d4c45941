#include "design/designer.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <limits>
#include <random>
#include <sstream>

#include "control/lqr.hpp"
#include "model/checked_model.hpp"
#include "sets/controllable.hpp"
#include "sets/invariant.hpp"
#include "tube/certificate.hpp"
#include "tube/model_error.hpp"
#include "util/error.hpp"
#include "util/progress.hpp"

namespace pcmpc::design {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using sets::Polytope;

namespace {

// Support of K E: sigma_{KE}(d) = sigma_E(K' d).
class ImageSupport final : public sets::SupportSet {
 public:
  ImageSupport(const MatrixXd& K, std::shared_ptr<const sets::SupportSet> E) : K_(K), E_(std::move(E)) {}
  Index dim() const override { return K_.rows(); }
  double support(const VectorXd& d) const override { return E_->support(K_.transpose() * d); }

 private:
  MatrixXd K_;
  std::shared_ptr<const sets::SupportSet> E_;
};

// "[l1, l2] .. [u1, u2]" of a set's bounding box, for messages
std::string boxString(const Polytope& P) {
  const auto bb = P.boundingBox();
  std::ostringstream os;
  os.precision(4);
  os << "[" << bb.first.transpose().format(Eigen::IOFormat(4, Eigen::DontAlignCols, ", ", ", ")) << "] .. ["
     << bb.second.transpose().format(Eigen::IOFormat(4, Eigen::DontAlignCols, ", ", ", ")) << "]";
  return os.str();
}

std::string vectorString(const VectorXd& v) {
  std::ostringstream os;
  os.precision(4);
  os << "[" << v.transpose().format(Eigen::IOFormat(4, Eigen::DontAlignCols, ", ", ", ")) << "]";
  return os.str();
}

// Relative distance to the feasible region's boundary along x0 within which x0 counts as on it.
constexpr double kBoundaryMargin = 1e-6;

struct Below {  // what a level inherits from the level below (the system for the Child)
  Polytope X, V;
  std::shared_ptr<const model::Model> model;  ///< what the nominal below follows (the plant for the Child)
};

// A gain's LQR design (a Riccati equation), if the choice asks for one.
MatrixXd designGain(const Gain& g, const MatrixXd& A, const MatrixXd& B) {
  if (g.K) return *g.K;
  MatrixXd K;
  try {  // a design that fails ((A, B) not stabilisable, (A, Q) not detectable) names its pointer
    K = control::dlqr(A, B, g.Q, g.R).K;
  } catch (const Error& e) {
    throw ConfigError(g.pointer, g.what + ": the LQR design failed: " + e.what());
  }
  checkStabilising(K, A, B, g.what, g.pointer);
  return K;
}

// Sample points of a box: a grid for n <= 3, random points otherwise (deterministic).
std::vector<VectorXd> boxSamples(const Polytope& P) {
  const auto [lo, hi] = P.boundingBox();
  const Index n = lo.size();
  std::vector<VectorXd> pts;
  if (n <= 3) {
    const int per = n == 1 ? 401 : (n == 2 ? 61 : 15);
    std::vector<int> idx(static_cast<size_t>(n), 0);
    for (;;) {
      VectorXd x(n);
      for (Index i = 0; i < n; ++i) x(i) = lo(i) + (hi(i) - lo(i)) * idx[static_cast<size_t>(i)] / (per - 1);
      pts.push_back(x);
      Index i = 0;
      while (i < n && ++idx[static_cast<size_t>(i)] == per) idx[static_cast<size_t>(i++)] = 0;
      if (i == n) break;
    }
  } else {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> ud(0, 1);
    for (int k = 0; k < 4000; ++k) {
      VectorXd x(n);
      for (Index i = 0; i < n; ++i) x(i) = lo(i) + (hi(i) - lo(i)) * ud(rng);
      pts.push_back(x);
    }
  }
  return pts;
}

// The compensated ancillary law needs f(x, u) = f(x, 0) + B u and (I - B B^+) g = const
// (the nonlinearity in the range of B): checked on samples of the state set.
void checkCompensation(const hierarchy::LevelSpec& s, const MatrixXd& B, const Polytope& X, const std::string& p) {
  const Index n = s.Ac.rows(), m = s.Bpinv.rows();
  const MatrixXd Pn = MatrixXd::Identity(n, n) - B * s.Bpinv;
  const VectorXd g0 = s.model->step(VectorXd::Zero(n), VectorXd::Zero(m));
  for (const VectorXd& x : boxSamples(X)) {
    const VectorXd f0 = s.model->step(x, VectorXd::Zero(m));
    for (Index i = 0; i < m; ++i) {
      const VectorXd e = VectorXd::Unit(m, i);
      if ((s.model->step(x, e) - f0 - B * e).lpNorm<Eigen::Infinity>() > 1e-8 * (1 + f0.lpNorm<Eigen::Infinity>())) {
        std::ostringstream os;
        os << "needs a model affine in u with the constant B of the linearisation; at x = [" << x.transpose() << "] it is not";
        throw ConfigError(p, os.str());
      }
    }
    if ((Pn * (f0 - s.Ac * x - g0)).lpNorm<Eigen::Infinity>() > 1e-8 * (1 + f0.lpNorm<Eigen::Infinity>())) {
      std::ostringstream os;
      os << "needs the nonlinearity f(x, 0) - A x in the range of B (matched); at x = [" << x.transpose() << "] it is not";
      throw ConfigError(p, os.str());
    }
  }
}

// Per input: max |K e - B^+ (g(z + e) - g(z))| over about 400 states z spread over X and, for
// each, the tube's vertices and every 7th point of a grid of its bounding box inside the tube.
VectorXd compensationInputBound(const hierarchy::LevelSpec& s, const Polytope& X) {
  const Index m = s.Bpinv.rows();
  std::vector<VectorXd> es;
  const MatrixXd V = s.tube.polytope.vertices();
  for (Index j = 0; j < V.cols(); ++j) es.push_back(V.col(j));
  for (const VectorXd& e : boxSamples(s.tube.polytope))
    if (s.tube.polytope.contains(e, 1e-12)) es.push_back(e);
  auto g = [&](const VectorXd& y) { return VectorXd(s.model->step(y, VectorXd::Zero(m)) - s.Ac * y); };
  VectorXd b = VectorXd::Zero(m);
  const std::vector<VectorXd> zs = boxSamples(X);
  const size_t stride = std::max<size_t>(1, zs.size() / 400);  // about 400 states spread over the box
  for (size_t iz = 0; iz < zs.size(); iz += stride) {
    const VectorXd& z = zs[iz];
    const VectorXd gz = g(z);
    for (size_t ie = 0; ie < es.size(); ie += (ie < static_cast<size_t>(V.cols()) ? 1 : 7))
      b = b.cwiseMax((s.K * es[ie] - s.Bpinv * (g(z + es[ie]) - gz)).cwiseAbs());
  }
  return b;
}


// A set's bounding box and facet count.
Box boxOf(const Polytope& P) {
  Box b;
  if (P.isEmpty()) {
    b.empty = true;
    return b;
  }
  std::tie(b.lower, b.upper) = P.boundingBox();
  b.facets = P.numConstraints();
  return b;
}

// Ordered vertices of a 2-D set, one per row (0 rows otherwise, or when they cannot be enumerated).
MatrixXd vertices2d(const Polytope& P) {
  if (P.dim() != 2 || P.isEmpty()) return MatrixXd(0, 2);
  try {
    return P.vertices2dOrdered().transpose();
  } catch (const std::exception&) {
    return MatrixXd(0, 2);
  }
}

// 2-D projections of a set onto every pair of coordinates (i < j), for plots of systems with more than
// two states: the polygon bounded by the supporting lines in 48 directions of the pair's plane (an
// outer approximation that converges to the projection), keyed "i,j", one corner per row.
std::map<std::string, MatrixXd> projections(const Polytope& P) {
  const Index n = P.dim();
  std::map<std::string, MatrixXd> out;
  if (n < 3 || n > 8 || P.isEmpty()) return out;
  constexpr int kDirections = 48;
  MatrixXd D = MatrixXd::Zero(kDirections, n);
  for (Index i = 0; i < n; ++i)
    for (Index j = i + 1; j < n; ++j) {
      for (int k = 0; k < kDirections; ++k) {
        const double th = 2.0 * M_PI * k / kDirections;
        D.row(k).setZero();
        D(k, i) = std::cos(th);
        D(k, j) = std::sin(th);
      }
      VectorXd h;
      try {
        h = P.supports(D);
      } catch (const std::exception&) {
        continue;
      }
      if (!h.allFinite()) continue;
      MatrixXd poly(kDirections, 2);
      for (int k = 0; k < kDirections; ++k) {  // corner of the lines of directions k and k+1
        const int k2 = (k + 1) % kDirections;
        Eigen::Matrix2d M;
        M << D(k, i), D(k, j), D(k2, i), D(k2, j);
        poly.row(k) = (M.inverse() * Eigen::Vector2d(h(k), h(k2))).transpose();
      }
      out[std::to_string(i) + "," + std::to_string(j)] = poly;
    }
  return out;
}

// Exact text of a matrix (hexadecimal floats), for the keys of shared designs.
void appendKey(std::string& key, const MatrixXd& M) {
  std::ostringstream os;
  os << std::hexfloat << M.rows() << 'x' << M.cols() << ':';
  for (Index i = 0; i < M.size(); ++i) os << M.data()[i] << ',';
  key += os.str();
  key += ';';
}

}  // namespace

// The MPC problem of a linear level as a top level, for ray shooting and controllable sets.
sets::LinearMpcSpec mpcSpec(const hierarchy::LevelSpec& s, bool withTube) {
  sets::LinearMpcSpec spec;
  spec.A = s.A;
  spec.B = s.B;
  spec.horizon = s.horizon;
  spec.blocking = s.blocking;
  spec.stateSet = s.X;
  spec.inputSet = s.V;
  spec.terminalSet = s.terminal;
  if (withTube) spec.initialTube = s.tube.polytope;
  spec.initialStateInX = s.initialStateInX;  // as the level's own problem (Level::build)
  return spec;
}

namespace {


// Vertices of the set of initial states from which the level's problem (as a top level, with its
// initial tube) is feasible: 2-D linear levels only, for plots (paper Fig. reach).
MatrixXd controllableVertices(const hierarchy::LevelSpec& top, const std::optional<Polytope>& terminal, bool withTube = true) {
  if (top.A.rows() != 2 || !terminal) return MatrixXd(0, 2);
  const util::ProgressStage stage(top.name + ": feasible region's vertices (for plots)");
  sets::LinearMpcSpec spec = mpcSpec(top, withTube);
  spec.terminalSet = terminal;
  try {
    return vertices2d(sets::controllableSet(spec));
  } catch (const std::exception& e) {
    spdlog::debug("controllable set of {} not computed: {}", top.name, e.what());
    return MatrixXd(0, 2);
  }
}

}  // namespace

// paper eq. (EP_stability): r_up (+) E_up inside the N-step controllable set of the controller
// that takes over when level `up` is dropped (the secondary under the lowest Parent, else the
// level below as the new top), with that controller's own horizon, sets and terminal set.
EpStability epStability(const hierarchy::LevelSpec& up, const hierarchy::LevelSpec& next) {
  EpStability r;
  r.checkedAgainst = next.name;
  r.horizon = next.horizon;
  auto notShown = [&](const std::string& why) {
    r.shown = false;
    r.reason = why;
    return r;
  };
  if (!next.linear) return notShown(next.name + " is nonlinear; checked empirically in the run");
  if (!next.terminal) return notShown(next.name + " has no terminal set");
  sets::LinearMpcSpec spec = mpcSpec(next, false);
  MatrixXd V;
  try {
    V = up.tube.polytope.vertices();
  } catch (const std::exception& e) {
    return notShown(std::string("the vertices of E could not be enumerated: ") + e.what());
  }
  Index pass = 0;
  for (Index j = 0; j < V.cols(); ++j) {
    const VectorXd v = V.col(j) + up.target;
    if (sets::rayShoot(spec, v, VectorXd::Zero(v.size()), 1.0).feasible)
      ++pass;
    else
      r.verticesNotSteerable.push_back(v);
  }
  r.verticesChecked = V.cols();
  r.verticesSteerable = pass;
  r.shown = pass == V.cols();
  if (pass < V.cols()) {
    std::ostringstream os;
    os << pass << " of " << V.cols() << " vertices of r (+) E are steerable into the terminal set of " << next.name
       << " in " << next.horizon << " steps";
    r.reason = os.str();
  }
  return r;
}

struct Designer::Impl {
  System sys;
  VectorXd x0;
  std::vector<std::string> warnings;
  // Tubes designed so far, by everything a design depends on: a Child's tube is the same for the
  // Child, the secondary and a TMPC with the same gain (one design, not three).
  std::map<std::string, tube::Tube> tubes;

  // Tube for the nonlinear error dynamics (tube/model_error.hpp): the designer is run for
  // W (+) R, R the box of the sampled model-error bound, until R stops growing (fixed point: R
  // depends on E's size for a Child, on the region E lets the level below reach for a Parent).
  template <class Design>
  tube::Tube designWithModelError(const hierarchy::LevelSpec& s, const tube::TubeContext& ctx, const ModelErrorOptions& o,
                                  const Below& below, bool isChild, const std::optional<Polytope>& stateSet, const std::string& name,
                                  const std::string& p, Design&& design) {
    const std::string op = ptr(p, "model_error");
    tube::SamplingOptions so;
    so.samples = o.samples;
    so.seed = o.seed;
    const double margin = o.margin;
    const int maxIt = o.maxIterations;
    const Index n = ctx.A.rows(), m = ctx.B.cols();
    const auto xb = below.X.boundingBox(), ub = below.V.boundingBox();
    auto widths = [&](const tube::Tube& t) {  // [max |e_i|; max |(K e)_j|] over E
      VectorXd h(n + m);
      for (Index i = 0; i < n; ++i)
        h(i) = std::max(t.support->support(VectorXd::Unit(n, i)), t.support->support(-VectorXd::Unit(n, i)));
      const ImageSupport ke(s.K, t.support);
      for (Index j = 0; j < m; ++j) h(n + j) = std::max(ke.support(VectorXd::Unit(m, j)), ke.support(-VectorXd::Unit(m, j)));
      return h;
    };
    auto sampled = [&](auto&& f) {  // sampling errors (a model fault, an unbounded box) name this pointer
      try {
        return f();
      } catch (const ConfigError&) {
        throw;
      } catch (const Error& e) {
        throw ConfigError(op, std::string("sampling the model error failed: ") + e.what());
      }
    };
    // Child: the plant's x+ against the level's model over X x U (x in X, u in U), and
    // M >= |J - [A B]| along z + s e, v + s K e: v + s K e lies in U (v in U (-) K E), and z + s e in
    // X, since x in X and z in X (-) E (z_0 too: LevelSpec::initialStateInX).
    VectorXd base = VectorXd::Zero(n);
    if (isChild && s.model.get() != below.model.get())
      base = sampled([&] { return tube::modelDifferenceBound(*below.model, *s.model, xb.first, xb.second, ub.first, ub.second, so); });
    MatrixXd M = MatrixXd::Zero(n, n + m);
    // the model-error bound R that a tube of widths h (= [max |e|; max |K e|] over E) implies
    auto boundFor = [&](const VectorXd& h) -> VectorXd {
      VectorXd rNext;
      if (isChild) {
        if (!s.linear && M.isZero(0.0))
          M = sampled([&] {
            return tube::jacobianDeviationBound(*s.model, ctx.A, ctx.B, xb.first, xb.second, ub.first, ub.second, so);
          });
        rNext = margin * (base + M * h);  // |r| <= M [|e|; |K e|]
      } else {
        // Theorem 2's warm start: the level below's nominal follows its model under this level's
        // ancillary law, e+ = A_K e + d, d = f_below(x, u) - (A x + B u), with x in z (+) E, z in
        // this level's state set (z_0 too: LevelSpec::initialStateInX), u in the input set below
        // (boxes: state_set (+) E within X_below)
        auto rb = xb;
        if (stateSet) {
          const auto sb = stateSet->boundingBox();
          rb.first = (sb.first - h.head(n)).cwiseMax(xb.first);
          rb.second = (sb.second + h.head(n)).cwiseMin(xb.second);
        }
        rNext = margin * sampled([&] { return tube::modelDifferenceBound(*below.model, *s.model, rb.first, rb.second, ub.first, ub.second, so); });
      }
      return rNext;
    };
    tube::Tube t;
    VectorXd r = margin * base, h = VectorXd::Zero(n + m);
    int it = 0;
    bool settled = false;
    for (; it < maxIt && !settled; ++it) {
      tube::TubeContext c = ctx;
      c.W = ctx.W.minkowskiSum(Polytope::symmetricBox(r));  // paper's W, enlarged by the model error
      t = design(c);
      h = widths(t);
      const VectorXd rNext = boundFor(h);
      if (!rNext.allFinite())
        throw ConfigError(op, "the model-error bound is not finite (tube E: box " + boxString(t.polytope) + ")");
      settled = ((rNext - r).array().abs() <= 1e-3 * r.array().abs() + 1e-12).all();
      r = rNext.cwiseMax(r);  // monotone: E only grows
      if (!settled && (h.head(n).array() > 0.5 * (xb.second - xb.first).array()).any())
        throw ConfigError(op, "the tube outgrows the state set while absorbing the model error (tube E: box " + boxString(t.polytope) +
                                  ", state set " + boxString(below.X) + ", model-error box half-widths " + vectorString(r) +
                                  "): shrink the region (state_set), or use a faster ancillary gain");
    }
    if (!settled)
      throw ConfigError(op, "the model-error bound did not settle in " + std::to_string(maxIt) + " designs (last half-widths " +
                                vectorString(r) + "); raise max_iterations");
    // designs for the settled bound itself, so that E is made for exactly the W (+) R its
    // certificate is checked against, until the final E's own bound lies inside that R (the
    // fixed point closes: R >= bound(E) for the E designed for W (+) R); R grows by 0.1 % a try
    bool closed = false;
    VectorXd rFinal, rDesigned;
    for (int extra = 0; extra < 20 && !closed; ++extra) {
      tube::TubeContext c = ctx;
      c.W = ctx.W.minkowskiSum(Polytope::symmetricBox(r));
      t = design(c);
      t.disturbance = c.W;
      rDesigned = r;
      rFinal = boundFor(widths(t));
      closed = (rFinal.array() <= r.array() * (1 + 1e-12) + 1e-15).all();
      if (!closed) r = rFinal.cwiseMax(r) * (1 + 1e-3);
      ++it;
    }
    r = rDesigned;  // the R the tube was designed (and is certified) for
    if (!closed) {
      t.guarantee = {tube::Guarantee::None, "the model-error fixed point did not close: the final tube's own bound " + vectorString(rFinal) +
                                                " exceeds the R it was designed for, " + vectorString(rDesigned)};
    }
    t.modelErrorBounded = true;
    tube::ModelErrorReport me;
    me.child = isChild;
    me.samples = so.samples;
    me.seed = so.seed;
    me.margin = margin;
    me.designs = it;
    me.halfWidths = r.head(n);
    if (isChild && !s.linear) me.jacobianDeviation = M;
    t.report.modelError = me;
    spdlog::info("{}: model-error bound {} after {} designs", name, vectorString(r), it);
    return t;
  }

  // LP certificate of the tube (A_K E (+) W subset E) and whether the level's guarantees hold;
  // a tube without one is a warning (an error under validate --strict).
  void certifyTube(hierarchy::LevelSpec& s, const tube::TubeContext& ctx, const MatrixXd& A, const MatrixXd& B, bool isChild,
                   const std::string& name, const std::string& p) {
    tube::Tube& t = s.tube;
    const Polytope& W = t.disturbance ? *t.disturbance : ctx.W;
    t.certificate = tube::certify(t.polytope, A + B * s.K, W);
    std::ostringstream why;
    if (!t.certificate.robustlyInvariant) {
      why << "the tube is not robustly invariant: A_K E (+) W leaves E at " << t.certificate.failingFacets << " of "
          << t.certificate.facets << " facets (largest excess " << t.certificate.worstExcess << ")";
    } else if (!s.linear && !s.compensate && !t.modelErrorBounded) {
      why << "the certificate holds for the linearisation at the target only: the model is nonlinear and the ancillary "
             "law does not cancel the nonlinearity (\"compensate\": true) and no model-error bound was designed in "
             "(tube \"model_error\")";
    } else if (isChild && t.disturbance && !t.disturbance->contains(ctx.W, 1e-9)) {
      why << "the tube was designed for a disturbance set that does not contain the system's W";
    }
    tube::GuaranteeState g{tube::Guarantee::Certified, ""};
    if (!why.str().empty()) g = {tube::Guarantee::None, why.str()};
    if (g.holds() && t.modelErrorBounded && t.report.modelError) {
      const tube::ModelErrorReport& me = *t.report.modelError;
      std::ostringstream os;
      os << "the model-error box R (half-widths " << vectorString(me.halfWidths) << ") is a sampled maximum ("
         << (me.child ? "Jacobian deviation" : "difference to the model below") << ", " << me.samples << " uniform samples and the box's corners, seed "
         << me.seed << ", margin " << me.margin << ")";
      g.lower(tube::Guarantee::Sampled, os.str());
    }
    // a reason the framework found while designing (the model-error fixed point did not close)
    if (t.guarantee.state == tube::Guarantee::None && !t.guarantee.note.empty()) g.lower(tube::Guarantee::None, t.guarantee.note);
    t.guarantee = g;
    if (!g.holds()) warnings.push_back(name + " (" + p + "): tube guarantees do not hold: " + g.note);
  }

  // The gap between the model the level's error really follows and its own prediction,
  //   d = f_below(x, u) - f_level(x, u)   (the plant for a Child, the model below for a Parent),
  // over the box the pair (x, u) stays in. The tube's certificate covers d only when W_below (+) D
  // lies in the disturbance set it was checked against (a Parent's W^P: paper Theorem 1 takes
  // W^P as given). Exact when both models are linear (an affine map's range over a box), sampled
  // otherwise. Levels whose tube absorbed a model-error bound, or whose law cancels the
  // nonlinearity (compensate), are covered by their own design.
  void checkModelGap(hierarchy::LevelSpec& s, const Below& below, bool isChild, const Polytope& Wbelow, const Polytope& Wcertified,
                     const std::string& name, const std::string& p) {
    tube::Tube& t = s.tube;
    if (!t.guarantee.holds() || t.modelErrorBounded) return;
    // the same model: no gap (a compensated law cancels the level's own nonlinearity, not a gap to
    // another model, so it is checked like any other level)
    if (s.model.get() == below.model.get()) return;
    const Index n = s.model->nx(), m = s.model->nu();
    // the box of (x, u): a Child's x in X, u in U; a Parent's z below in (Z^P (+) E^P) cap X_below,
    // its input in V_below (Theorem 2's warm start: v below = v^P + K^P (z below - z^P))
    auto xb = below.X.boundingBox();
    const auto ub = below.V.boundingBox();
    if (!isChild) {
      const auto zb = s.X.boundingBox();
      VectorXd h(n);
      for (Index i = 0; i < n; ++i)
        h(i) = std::max(t.support->support(VectorXd::Unit(n, i)), t.support->support(-VectorXd::Unit(n, i)));
      xb.first = (zb.first - h).cwiseMax(xb.first);
      xb.second = (zb.second + h).cwiseMin(xb.second);
    }
    VectorXd gap;
    bool exact = false;
    const auto sb = below.model->structure(), sl = s.model->structure();
    if (sb && sb->linear && sl && sl->linear) {
      // max over the box of |(A_b - A) x + (B_b - B) u|, per row: |D c| + |D| r (c the centre, r the half-widths)
      MatrixXd D(n, n + m);
      D << sb->A - sl->A, sb->B - sl->B;
      VectorXd lo(n + m), hi(n + m);
      lo << xb.first, ub.first;
      hi << xb.second, ub.second;
      gap = VectorXd::Zero(n);
      for (Index i = 0; i < n; ++i) {  // a zero entry adds nothing, also along an unbounded coordinate
        double up = 0, down = 0;          // max and min of row i over the box
        for (Index j = 0; j < n + m; ++j) {
          const double a = D(i, j);
          if (a == 0.0) continue;
          up += a > 0 ? a * hi(j) : a * lo(j);
          down += a > 0 ? a * lo(j) : a * hi(j);
        }
        gap(i) = std::max(std::abs(up), std::abs(down));
      }
      exact = true;
    } else {
      tube::SamplingOptions so;  // 4000 uniform points and the box's corners, seed 1
      try {
        gap = tube::modelDifferenceBound(*below.model, *s.model, xb.first, xb.second, ub.first, ub.second, so);
      } catch (const Error& e) {  // (an unbounded box, a model fault): no bound, so no guarantee
        t.guarantee = {tube::Guarantee::None, std::string("the gap between the model below and this level's prediction could not be "
                                                          "sampled (") + e.what() + "), so the tube's disturbance set is not shown to cover it"};
        warnings.push_back(name + " (" + p + "): tube guarantees do not hold: " + t.guarantee.note);
        return;
      }
    }
    const Polytope& Wc = Wcertified;  // what certifyTube checked the tube against
    const bool bounded = gap.allFinite();
    const Polytope need = bounded ? Wbelow.minkowskiSum(Polytope::symmetricBox(gap)) : Wbelow;
    const std::string what = isChild ? "the plant's model and the Child's prediction" : "the model below (" + below.model->name() + ") and this level's prediction";
    std::ostringstream os;
    os << "the gap between " << what << " reaches half-widths " << vectorString(gap) << (exact ? " (exact: both linear)" : " (sampled: 4000 points and the corners, seed 1)")
       << " over the box " << vectorString(xb.first) << " .. " << vectorString(xb.second) << " of the state below";
    if (!bounded || !Wc.contains(need, 1e-9)) {
      const auto wb = Wc.boundingBox();
      os << ", which the disturbance set the tube was checked against (within " << vectorString(wb.first) << " .. " << vectorString(wb.second)
         << (t.disturbance ? (isChild ? ", the designer's" : ", W^P") : (isChild ? ", the system's W" : ", {0}: no W^P given")) << ") does not cover: the tube can be left; design it with tube \"model_error\" or give a disturbance that covers the gap";
      t.guarantee = {tube::Guarantee::None, os.str()};
      warnings.push_back(name + " (" + p + "): tube guarantees do not hold: " + os.str());
      return;
    }
    if (!exact) t.guarantee.lower(tube::Guarantee::Sampled, os.str() + ", covered by the tube's disturbance set");
  }

  // Phase 2 of a level: its LQR gains, tube, certificate, tightened sets, terminal set and cost,
  // and the compensation check (samples of the model over the state set), on the sets of the
  // level below.
  hierarchy::LevelSpec buildLevel(LevelChoice& d, const Below& below, LevelReport& report) {
    hierarchy::LevelSpec s = std::move(d.spec);
    const std::string& p = d.pointer;
    const std::string& name = s.name;
    const MatrixXd& A = d.A;
    const MatrixXd& B = d.B;
    const Index n = s.model->nx(), m = s.model->nu();
    s.K = designGain(d.ancillary, A, B);
    if (s.compensate) checkCompensation(s, B, below.X, ptr(ptr(p, "ancillary"), "compensate"));
    // tube
    const bool isChild = d.isChild;
    tube::TubeContext ctx{A, B, s.K, isChild ? sys.W : Polytope::point(VectorXd::Zero(n))};
    std::optional<util::ProgressStage> stage;
    stage.emplace(name + ": tube (" + d.designerName + ") and its certificate");
    auto design = [&](const tube::TubeContext& c) {
      try {
        return d.designer->design(c);
      } catch (const ConfigError& e) {  // the designer's pointers are relative to its options
        throw e.under(ptr(ptr(p, "tube"), "options"));
      } catch (const Error& e) {
        throw ConfigError(ptr(p, "tube"), e.what());
      } catch (const std::exception& e) {  // copied here: the exception object may live in the plugin's code
        throw ConfigError(ptr(p, "tube"), "tube designer '" + d.designerName + "' failed: " + e.what());
      }
    };
    // everything the design depends on: the designer and its options, A, B, K, W
    std::string tubeKey = d.designerKey.empty() ? "designer@" + std::to_string(reinterpret_cast<std::uintptr_t>(d.designer.get()))
                                                : d.designerKey;
    tubeKey += isChild ? "|child|" : "|parent|";
    appendKey(tubeKey, ctx.A);
    appendKey(tubeKey, ctx.B);
    appendKey(tubeKey, ctx.K);
    appendKey(tubeKey, ctx.W.H());
    appendKey(tubeKey, ctx.W.h());
    if (d.modelError) {  // the model-error bound also depends on the models and the sets below
      const ModelErrorOptions& o = *d.modelError;
      tubeKey += "|model_error:" + std::to_string(o.samples) + "," + std::to_string(o.seed) + "," + std::to_string(o.maxIterations) + ",";
      appendKey(tubeKey, MatrixXd::Constant(1, 1, o.margin));
      appendKey(tubeKey, below.X.H());
      appendKey(tubeKey, below.V.H());
      appendKey(tubeKey, below.X.h());
      appendKey(tubeKey, below.V.h());
      tubeKey += isChild ? std::string("system") : std::to_string(reinterpret_cast<std::uintptr_t>(below.model.get()));
      tubeKey += "|" + d.modelKey + "|";
      if (d.stateSet) appendKey(tubeKey, *d.stateSet);
    }
    if (const auto it = tubes.find(tubeKey); it != tubes.end()) {
      s.tube = it->second;
      s.tube.report.sameAs = it->second.report.designedFor;
    } else if (d.modelError) {
      std::optional<Polytope> stateSet;
      if (d.stateSet) stateSet = Polytope::symmetricBox(*d.stateSet);
      s.tube = designWithModelError(s, ctx, *d.modelError, below, isChild, stateSet, name, ptr(p, "tube"), design);
    } else {
      s.tube = design(ctx);
    }
    s.initialStateInX = s.tube.modelErrorBounded;  // the bound holds along z_0 -> x (LevelSpec)
    if (!tubes.count(tubeKey)) {
      s.tube.report.designedFor = name;
      tubes.emplace(tubeKey, s.tube);
    }
    certifyTube(s, ctx, A, B, isChild, name, ptr(p, "tube"));
    stage.emplace(name + ": tightened sets X (-) E, V (-) K E");
    // tightened sets: X_l = X_{l-1} (-) E_l, V_l = V_{l-1} (-) K_l E_l (paper eqs. state, input)
    s.X = below.X.pontryagin(*s.tube.support);
    if (d.stateSet) {
      // a smaller nominal state set than X (-) E (e.g. the domain where a Parent's model error holds)
      const Polytope given = Polytope::symmetricBox(*d.stateSet);
      if (!s.X.contains(given, 1e-9))
        throw ConfigError(ptr(p, "state_set"), "must lie inside the tightened state set X (-) E: state_set " + boxString(given) +
                                                   ", X (-) E within " + (s.X.isEmpty() ? std::string("(empty)") : boxString(s.X)) + " (tube E within " +
                                                   boxString(s.tube.polytope) + "); shrink state_set or the tube");
      s.X = given;
    }
    if (s.X.isEmpty())
      throw ConfigError(ptr(p, "tube"), "the tightened state set X (-) E is empty: the tube is too large for the state constraints (tube E: box " +
                                            boxString(s.tube.polytope) + ", " + std::to_string(s.tube.polytope.numConstraints()) +
                                            " facets; the state set it must fit in: box " + boxString(below.X) + ")");
    std::optional<VectorXd> compensationBound;
    if (s.compensate) {
      // V = V_below (-) {K e - B^+ (g(z + e) - g(z))}: the box of that set, sampled, plus 2 %
      const VectorXd b = compensationInputBound(s, below.X);
      compensationBound = b;
      s.V = below.V.pontryagin(Polytope::symmetricBox(1.02 * b));
      std::ostringstream os;
      os << "the compensated law's input margin |K e - B^+ (g(z + e) - g(z))| <= " << vectorString(b)
         << " (+ 2 %) is a sampled maximum (about 400 states over X, the tube's vertices and a grid inside it), and so is the "
            "check that the nonlinearity is matched";
      s.tube.guarantee.lower(tube::Guarantee::Sampled, os.str());
    } else {
      s.V = below.V.pontryagin(ImageSupport(s.K, s.tube.support));
    }
    if (d.inputSet) {
      const Polytope given = Polytope::symmetricBox(*d.inputSet);
      if (!s.V.contains(given, 1e-9))
      {
        warnings.push_back(name + ": input_set is larger than U (-) K E; the actual input may leave U");
        if (s.tube.modelErrorBounded && s.tube.guarantee.holds())  // the model-error bound was sampled over U
          s.tube.guarantee = {tube::Guarantee::None, "input_set is larger than U (-) K E, so the input may leave U, where the model-error bound was sampled"};
      }
      s.V = given;
    }
    if (s.V.isEmpty())
      throw ConfigError(ptr(p, "tube"), "the tightened input set V (-) K E is empty: K E does not fit in the input constraints (input set: box " +
                                            boxString(below.V) + ")");
    checkModelGap(s, below, isChild, isChild ? sys.W : Polytope::point(VectorXd::Zero(n)), s.tube.disturbance ? *s.tube.disturbance : ctx.W,
                  name, p);
    stage.emplace(name + ": terminal set");
    // terminal set and cost
    const std::string tp = ptr(p, "terminal");
    if (d.terminalGain) {
      s.Kf = designGain(*d.terminalGain, A, B);
    } else {
      try {
        s.Kf = control::dlqr(A, B, s.Q, s.R).K;
      } catch (const Error& e) {
        throw ConfigError(tp, std::string("the default terminal gain (the LQR gain of the level's model for /cost/Q and /cost/R) "
                                          "cannot be designed: ") + e.what());
      }
    }
    if (d.terminal == TerminalKind::MaxInvariant) {
      // the set is invariant under z+ = r + A_K (z - r): it holds r with v_ss, or it is empty
      if (!s.X.contains(s.target, 1e-9))
        throw ConfigError(tp, "the target " + vectorString(s.target) + " lies outside the level's tightened state set (box " + boxString(s.X) +
                                  "): a max-invariant terminal set around it is empty");
      if (!s.V.contains(s.vss, 1e-9))
        throw ConfigError(tp, "the steady input at the target, " + vectorString(s.vss) + ", lies outside the level's tightened input set (box " +
                                  boxString(s.V) + "; the input bounds minus K E of every tube below and of this one): a "
                                  "max-invariant terminal set around the target is empty");
      Polytope Xr = s.X.translate(-s.target);
      if (d.terminalSymmetric) {
        const auto bb = Xr.boundingBox();
        Xr = Polytope::symmetricBox(bb.first.cwiseAbs().cwiseMin(bb.second.cwiseAbs()));
      }
      const Polytope Ve = s.V.translate(-s.vss);
      sets::InvariantOptions io;
      io.maxIterations = d.terminalMaxIterations;
      try {
        s.terminal = sets::maxPositiveInvariant(A + B * s.Kf, sets::feedbackAdmissible(Xr, Ve, s.Kf), io).set.translate(s.target);
      } catch (const Error& e) {
        throw ConfigError(tp, e.what());
      }
    } else if (d.terminal == TerminalKind::Box) {
      s.terminal = Polytope::symmetricBox(*d.terminalHalfWidths).translate(s.target);
    } else if (d.terminal == TerminalKind::Point) {
      s.terminal = Polytope::point(s.target);
    }
    if (s.terminal && s.terminal->isEmpty()) throw ConfigError(tp, "the terminal set is empty");
    s.P = d.terminalCost ? *d.terminalCost : control::terminalCost(A, B, s.Kf, s.Q, s.R);
    stage.reset();
    // report
    report.name = name;
    report.model = s.model->name();
    report.linear = s.linear;
    report.horizon = s.horizon;
    report.blocking = s.blocking;
    report.updateEvery = s.updateEvery;
    report.target = s.target;
    report.K = s.K;
    report.Kf = s.Kf;
    report.P = s.P;
    report.tube = s.tube;
    report.tubeBox = boxOf(s.tube.polytope);
    report.maxAbsE.resize(n);
    for (Index i = 0; i < n; ++i)
      report.maxAbsE(i) = std::max(s.tube.support->support(VectorXd::Unit(n, i)), s.tube.support->support(-VectorXd::Unit(n, i)));
    report.maxAbsKe.resize(m);
    for (Index i = 0; i < m; ++i) report.maxAbsKe(i) = s.tube.support->support(s.K.row(i).transpose());
    report.tubeVertices = vertices2d(s.tube.polytope);
    report.tubeProjections = projections(s.tube.polytope);
    report.tightenedState = boxOf(s.X);
    report.tightenedInput = boxOf(s.V);
    report.compensationInputBound = compensationBound;  // sampled max |u - v|
    if (s.terminal) {
      report.terminalBox = boxOf(*s.terminal);
      report.terminalVertices = vertices2d(*s.terminal);
    }
    return s;
  }

  // A controller: the sets of every level (Child first), the secondary, the design checks, ray
  // shooting along x0 and the controllable sets for plots.
  ControllerDesign buildController(ControllerChoice& d) {
    const std::string& name = d.name;
    ControllerDesign cd;
    cd.name = name;
    ControllerReport& report = cd.report;
    report.controller = name;
    report.type = d.type == ControllerType::Tmpc ? "tmpc" : "stack";
    const Below sysBelow{sys.X, sys.U, sys.model};
    if (d.type == ControllerType::Tmpc) {
      LevelReport lr;
      hierarchy::LevelSpec spec = buildLevel(d.levels.front(), sysBelow, lr);
      report.levels.push_back(std::move(lr));
      if (spec.linear) {
        report.ray = rayFrom(spec);
        report.controllableVertices = controllableVertices(spec, spec.terminal);
      }
      cd.controller = std::make_unique<hierarchy::StackController>(name, std::vector<hierarchy::LevelSpec>{std::move(spec)}, std::nullopt);
      return cd;
    }
    std::vector<hierarchy::LevelSpec> specs;
    std::vector<LevelReport> reports;
    Below below = sysBelow;
    for (LevelChoice& lc : d.levels) {  // Child first: tightening runs upwards
      LevelReport lr;
      specs.push_back(buildLevel(lc, below, lr));
      reports.push_back(std::move(lr));
      below = Below{specs.back().X, specs.back().V, specs.back().model};
    }
    LevelReport sr;
    hierarchy::LevelSpec secSpec = buildLevel(*d.secondary, sysBelow, sr);
    // the Child as a top level uses the secondary's terminal set (for the design checks)
    specs.front().terminal = secSpec.terminal;
    // start-up checks
    for (size_t l = 1; l < specs.size(); ++l) {
      const auto& up = specs[l];
      const util::ProgressStage ep(up.name + ": hand-over check (paper eq. EP_stability)");
      reports[l].epStability = epStability(up, l == 1 ? secSpec : specs[l - 1]);
      if (!reports[l].epStability->shown)
        warnings.push_back(up.name + ": could not show E subset of the controllable set of the controller that takes over (paper eq. EP_stability): " +
                           reports[l].epStability->reason);
    }
    // The hand-over (paper section "Stability"): the lowest Parent is dropped once the Child's
    // nominal enters r (+) E_P, and that nominal settles at the Child's own target. (Higher levels'
    // targets may be waypoints that the nominal below only passes through: not checked.)
    if (specs.size() > 1) {
      const auto& up = specs[1];
      const auto& low = specs[0];
      const double out = up.tube.polytope.distance(low.target - up.target);
      if (out > 1e-9) {
        std::ostringstream os;
        os.precision(4);
        os << out;
        warnings.push_back(up.name + ": the target of " + low.name + " lies " + os.str() + " outside r (+) E of " + up.name +
                           " (a facet distance): the Child's nominal settles outside the hand-over set, so the secondary takes over "
                           "only if the Child's path crosses it; choose targets whose difference lies inside E");
      }
    }
    if (specs.back().linear) {
      report.ray = rayFrom(specs.back());
      report.controllableVertices = controllableVertices(specs.back(), specs.back().terminal);
    }
    if (specs.front().linear) report.childControllableVertices = controllableVertices(specs.front(), secSpec.terminal, false);
    for (auto it = reports.rbegin(); it != reports.rend(); ++it) report.levels.push_back(std::move(*it));
    report.secondary = std::move(sr);
    std::function<bool(const VectorXd&)> reaches;
    if (d.trigger == Trigger::Paper) {
      // paper section C-MPC: the Parent is re-solved when x_k is outside Z^C_N (+) E^C, the set of
      // states from which the Child alone (its horizon, sets and the secondary's terminal set)
      // reaches the terminal region: one feasibility LP per step (linear Childs)
      sets::LinearMpcSpec reach = mpcSpec(specs.front(), true);
      reach.terminalSet = secSpec.terminal;
      reaches = [reach](const VectorXd& x) { return sets::rayShoot(reach, x, VectorXd::Zero(x.size()), 1.0).feasible; };
    }
    report.resolveTrigger = d.trigger == Trigger::Paper ? "paper" : "tube-exit";
    cd.controller = std::make_unique<hierarchy::StackController>(name, std::move(specs), std::move(secSpec));
    if (reaches) cd.controller->setPaperTrigger(std::move(reaches));
    return cd;
  }

  // Largest t with x0 * t / |x0| feasible for the controller's top problem (x0 direction).
  RayDistance rayFrom(const hierarchy::LevelSpec& top) const {
    const util::ProgressStage stage(top.name + ": feasible region along x0 (ray shooting)");
    const VectorXd d = x0.norm() > 0 ? VectorXd(x0 / x0.norm()) : VectorXd::Unit(x0.size(), 0);
    const auto r = sets::rayShoot(mpcSpec(top, true), VectorXd::Zero(x0.size()), d, 1e7);
    RayDistance rd;
    rd.direction = d;
    rd.distance = r.any ? r.t : 0.0;
    rd.nearest = r.any ? r.tMin : 0.0;
    rd.feasibleAtOrigin = r.feasible;
    rd.x0Distance = x0.norm();
    // x0 in [near, far] along d (the feasible t are an interval; a region without the origin is
    // met only beyond its near end); on the boundary counts as inside (LP tolerance ~1e-7)
    rd.x0Feasible = r.any && r.t >= x0.norm() * (1 - kBoundaryMargin) && r.tMin <= x0.norm() * (1 + kBoundaryMargin) + 1e-12;
    return rd;
  }
};

Designer::Designer(System system, VectorXd x0) : impl_(std::make_unique<Impl>()) {
  impl_->sys = std::move(system);
  impl_->x0 = std::move(x0);
}

Designer::~Designer() = default;

ControllerDesign Designer::design(ControllerChoice& c) { return impl_->buildController(c); }

const std::vector<std::string>& Designer::warnings() const { return impl_->warnings; }

std::pair<MatrixXd, MatrixXd> predictionModel(const model::Model& m, const VectorXd& r, const VectorXd& v) {
  if (auto st = m.structure()) return {st->A, st->B};
  return m.linearize(r, v);
}

VectorXd steadyInput(const model::Model& m, const VectorXd& target, const std::string& pointer) {
  // steady input at the target: (A - I) r + B v = 0 (least squares), checked on the real model
  const auto [A0, B0] = predictionModel(m, target, VectorXd::Zero(m.nu()));
  VectorXd vss = B0.completeOrthogonalDecomposition().solve(VectorXd(target - A0 * target));
  const double tol = 1e-8 * (1 + target.lpNorm<Eigen::Infinity>());
  auto residual = [&](const VectorXd& v, VectorXd& res) {  // f(r, v) - r, or false where the model cannot evaluate
    try {
      res = m.step(target, v) - target;
    } catch (const model::ModelFault&) {
      return false;
    }
    return res.allFinite();
  };
  VectorXd res;
  bool finite = residual(vss, res);
  // A nonlinear model: the linear part's steady input is a first guess; Gauss-Newton on f(r, v) = r
  // with the model's own input Jacobian, halving a step that does not reduce the residual.
  const auto st = m.structure();
  for (int it = 0; it < 50 && !(st && st->linear) && !(finite && res.lpNorm<Eigen::Infinity>() <= tol); ++it) {
    if (!finite) break;
    MatrixXd Fu;
    try {
      Fu = m.linearize(target, vss).second;
    } catch (const model::ModelFault&) {
      break;
    }
    const VectorXd dv = Fu.completeOrthogonalDecomposition().solve(VectorXd(-res));
    if (!dv.allFinite()) break;
    double step = 1.0;
    bool better = false;
    VectorXd trial, tres;
    for (int h = 0; h < 30 && !better; ++h, step *= 0.5) {
      trial = vss + step * dv;
      better = residual(trial, tres) && tres.norm() < res.norm();
    }
    if (!better) break;
    vss = trial;
    res = tres;
  }
  if (!(finite && res.lpNorm<Eigen::Infinity>() <= tol)) {
    std::ostringstream os;
    os.precision(3);
    os << "the target is not a steady state of model '" << m.name() << "' (no input found keeps it there: the best one, v = "
       << vectorString(vss) << ", leaves |f(r, v) - r| = " << (finite ? res.lpNorm<Eigen::Infinity>() : std::numeric_limits<double>::infinity())
       << ", above " << tol << ")";
    throw ConfigError(pointer, os.str());
  }
  return vss;
}

void checkStabilising(const MatrixXd& K, const MatrixXd& A, const MatrixXd& B, const std::string& what, const std::string& p) {
  const double rho = control::spectralRadius(A + B * K);
  if (!(rho < 1.0)) {
    std::ostringstream os;
    os << what << " does not stabilise the level's model: spectral radius of A + B K is " << rho
       << " (pcmpc's convention is u = v + K (x - z); MATLAB's dlqr gain K enters here as -K)";
    throw ConfigError(p, os.str());
  }
}

void checkStack(const ControllerChoice& d) {
  if (d.type == ControllerType::Tmpc) {
    if (d.levels.front().spec.asyncDelay > 0) throw ConfigError(ptr(d.pointer, "async"), "only a Parent of a stack can be asynchronous");
    return;
  }
  for (size_t l = 1; l < d.levels.size(); ++l) {
    const auto& up = d.levels[l].spec;
    const auto& low = d.levels[l - 1].spec;
    const std::string upPtr = d.levels[l].pointer;
    // paper section on the update periods: M_l < N_l - N_{l-1}
    if (up.updateEvery >= up.horizon - low.horizon)
      throw ConfigError(ptr(upPtr, "update_every"), "must be below N_parent - N_child = " + std::to_string(up.horizon) + " - " +
                                                        std::to_string(low.horizon) + " = " + std::to_string(up.horizon - low.horizon) +
                                                        " so the Parent's corridor covers the level below until its next solve");
    if (up.asyncDelay > 0) {  // 1 <= d <= M, top Parent of a bi-level stack (docs/composing-hierarchies.md)
      const std::string ap = ptr(upPtr, "async");
      if (d.levels.size() != 2)
        throw ConfigError(ap, "an asynchronous Parent is supported on the top Parent of a bi-level stack (this stack has " +
                                  std::to_string(d.levels.size()) + " levels)");
      if (up.asyncDelay > up.updateEvery)
        throw ConfigError(ptr(ap, "delay"), "must be at most update_every = " + std::to_string(up.updateEvery) +
                                                " (one plan in flight at a time)");
      if (!up.linear) throw ConfigError(ap, "an asynchronous Parent must be a linear level");
    }
    if (low.asyncDelay > 0) throw ConfigError(ptr(d.levels[l - 1].pointer, "async"), "only a Parent can be asynchronous");
    if (up.updateEvery % low.updateEvery != 0)
      throw ConfigError(ptr(upPtr, "update_every"), "update periods must nest: a multiple of the level below's (" +
                                                        std::to_string(low.updateEvery) + ")");
  }
  if (d.trigger == Trigger::Paper) {
    if (d.levels.back().spec.asyncDelay > 0)
      throw ConfigError(d.triggerPointer, "\"paper\" re-solves the Parent whenever x_k leaves the Child's reach; with an asynchronous Parent use \"tube-exit\"");
    if (!d.levels.front().spec.linear) throw ConfigError(d.triggerPointer, "\"paper\" needs a linear Child (its reach is an LP); use \"tube-exit\"");
  }
}

std::vector<std::string> checkInitialState(const std::vector<const ControllerReport*>& reports, const VectorXd& x0v) {
  std::vector<std::string> outside;
  bool anyInsideOrUnknown = false;
  std::ostringstream x0;
  x0 << "[" << x0v.transpose().format(Eigen::IOFormat(6, Eigen::DontAlignCols, ", ", ", ")) << "]";
  for (const ControllerReport* c : reports) {
    if (!c->ray || c->ray->x0Feasible) {
      anyInsideOrUnknown = true;
      continue;
    }
    const RayDistance& r = *c->ray;
    std::ostringstream os;
    os.precision(6);
    if (r.distance <= 0 && !r.feasibleAtOrigin)
      os << c->controller << ": its problem is infeasible along x0's whole direction, the origin included";
    else if (r.x0Distance < r.nearest)
      os << c->controller << ": along x0's direction it is feasible from " << r.nearest << " to " << r.distance << " only, x0 is at "
         << r.x0Distance << " (the region does not hold the origin)";
    else {
      os << c->controller << ": feasible up to " << r.distance << " along x0's direction, x0 is at " << r.x0Distance << " ("
         << r.x0Distance - r.distance << " outside";
      if (r.distance > 0) os << ", " << r.x0Distance / r.distance << " times the feasible distance";
      os << ")";
    }
    outside.push_back(os.str());
  }
  if (!anyInsideOrUnknown) {
    std::string msg = "x0 = " + x0.str() + " lies outside the feasible region of every controller (ray shooting from the origin):";
    for (const auto& o : outside) msg += "\n  " + o;
    msg += "\nmove x0 closer to the target, lengthen a horizon, or add a Parent level";
    throw ConfigError("/simulation/x0", msg);
  }
  std::vector<std::string> warnings;
  for (const auto& o : outside) warnings.push_back("x0 = " + x0.str() + " is outside the feasible region of " + o);
  // x0 within the LP's tolerance of the region's boundary: inside for the ray, but the first
  // solve's own solver may find the problem infeasible (its tolerances differ), and then the
  // run starts without its guarantees
  for (const ControllerReport* c : reports)
    if (c->ray && c->ray->x0Feasible && c->ray->distance < c->ray->x0Distance * (1 + kBoundaryMargin)) {
      std::ostringstream os;
      os.precision(8);
      os << "x0 = " << x0.str() << " lies on the boundary of the feasible region of " << c->controller << " (feasible up to "
         << c->ray->distance << " along x0's direction, x0 at " << c->ray->x0Distance
         << "): its first solve may be reported infeasible, and the run would then start without the guarantees of paper "
            "Theorems 1-2; move x0 inside";
      warnings.push_back(os.str());
    }
  return warnings;
}

}  // namespace pcmpc::design
