#include "config/hierarchy.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <map>
#include <limits>
#include <random>
#include <tuple>
#include <sstream>

#include "control/lqr.hpp"
#include "model/checked_model.hpp"
#include "sets/controllable.hpp"
#include "sets/invariant.hpp"
#include "tube/certificate.hpp"
#include "tube/model_error.hpp"
#include "tube/tube_designer.hpp"
#include "util/error.hpp"
#include "util/progress.hpp"

namespace pcmpc::config {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using sets::Polytope;

const Json& hierarchySchema() {
  static const Json schema = Json::parse(R"JSON({
  "type": "object", "additionalProperties": false, "required": ["system", "cost", "controllers", "simulation"],
  "properties": {
    "description": {"type": "string"},
    "plugin_paths": {"type": "array", "items": {"type": "string"}},
    "system": {"type": "object", "additionalProperties": false, "required": ["model", "state_bounds", "input_bounds"],
      "properties": {
        "model": {"type": "object", "additionalProperties": false, "required": ["plugin"],
                  "properties": {"plugin": {"type": "string"}, "options": {"type": "object"}}},
        "state_bounds": {"type": "object", "additionalProperties": false, "required": ["lower", "upper"],
                         "properties": {"lower": {"type": "array"}, "upper": {"type": "array"}}},
        "input_bounds": {"type": "object", "additionalProperties": false, "required": ["lower", "upper"],
                         "properties": {"lower": {"type": "array"}, "upper": {"type": "array"}}},
        "disturbance": {"type": "object", "additionalProperties": false, "required": ["lower", "upper"],
                        "properties": {"lower": {"type": "array"}, "upper": {"type": "array"}}},
        "state_names": {"type": "array", "items": {"type": "string"}},
        "input_names": {"type": "array", "items": {"type": "string"}},
        "units": {"type": "object", "additionalProperties": false,
                  "properties": {"states": {"type": "array", "items": {"type": "string"}},
                                 "inputs": {"type": "array", "items": {"type": "string"}}}}}},
    "cost": {"type": "object", "additionalProperties": false, "required": ["Q", "R"],
             "properties": {"Q": {"type": "array"}, "R": {"type": "array"}}},
    "controllers": {"type": "object", "minItems": 1, "additionalProperties": {"type": "object"}},
    "simulation": {"type": "object", "additionalProperties": false, "required": ["x0", "steps"],
      "properties": {
        "x0": {"type": "array"},
        "steps": {"type": "integer", "minimum": 1, "maximum": 10000000},
        "disturbance": {"type": "object", "additionalProperties": false,
          "properties": {"kind": {"enum": ["uniform", "vertices", "zero", "file"]},
                         "seed": {"type": "integer", "minimum": 0, "maximum": 18446744073709551615}, "file": {"type": "string"}}}}},
    "output": {"type": "object", "additionalProperties": false, "properties": {"directory": {"type": "string"}}},
    "reference": {"type": "object", "additionalProperties": false, "required": ["source"],
      "properties": {"source": {"type": "string"},
                     "ms_per_iteration": {"type": "object", "additionalProperties": {"type": "number", "exclusiveMinimum": 0}},
                     "ms_per_solve": {"type": "object", "additionalProperties": {"type": "number", "exclusiveMinimum": 0}}}}
  }})JSON");
  return schema;
}

namespace {

const Json& levelSchema() {
  static const Json s = Json::parse(R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "type": {"enum": ["tmpc", "stack"]},
    "description": {"type": "string"},
    "role": {"enum": ["parent", "child"]},
    "horizon": {"type": "integer", "minimum": 1, "maximum": 1000},
    "blocking": {"type": "integer", "minimum": 1},
    "update_every": {"type": "integer", "minimum": 1},
    "target": {"type": "array"},
    "model": {"type": "object", "additionalProperties": false, "required": ["plugin"],
              "properties": {"plugin": {"type": "string"}, "options": {"type": "object"}}},
    "ancillary": {"type": "object", "additionalProperties": false,
                  "properties": {"K": {"type": "array"}, "compensate": {"type": "boolean"},
                                 "lqr": {"type": "object", "additionalProperties": false, "required": ["Q", "R"],
                                         "properties": {"Q": {"type": "array"}, "R": {"type": "array"}}}}},
    "tube": {"type": "object", "additionalProperties": false, "required": ["designer"],
             "properties": {"designer": {"type": "string"}, "options": {"type": "object"},
                            "model_error": {"type": "object", "additionalProperties": false,
                                            "properties": {"samples": {"type": "integer", "minimum": 1, "maximum": 10000000},
                                                           "seed": {"type": "integer", "minimum": 0},
                                                           "margin": {"type": "number", "minimum": 1},
                                                           "max_iterations": {"type": "integer", "minimum": 1, "maximum": 1000}}}}},
    "terminal": {"type": "object", "additionalProperties": false,
                 "properties": {"set": {"enum": ["max-invariant", "box", "point", "none"]},
                                "gain": {"type": ["string", "object"], "additionalProperties": false,
                                         "properties": {"K": {"type": "array"},
                                                        "lqr": {"type": "object", "additionalProperties": false, "required": ["Q", "R"],
                                                                "properties": {"Q": {"type": "array"}, "R": {"type": "array"}}}}},
                                "half_widths": {"type": "array"},
                                "symmetric": {"type": "boolean"},
                                "cost": {"type": "array"},
                                "max_iterations": {"type": "integer", "minimum": 1}}},
    "solver": {"type": "object", "additionalProperties": false, "required": ["plugin"],
               "properties": {"plugin": {"type": "string"}, "options": {"type": "object"}}},
    "row_screening": {"type": "boolean"},
    "deadline_ms": {"type": "number", "exclusiveMinimum": 0},
    "async": {"type": "object", "additionalProperties": false, "required": ["delay"],
              "properties": {"delay": {"type": "integer", "minimum": 1}, "budget_ms": {"type": "number", "exclusiveMinimum": 0},
                             "wait": {"type": "boolean"}}},
    "input_set": {"type": "object", "additionalProperties": false, "required": ["half_widths"],
                  "properties": {"half_widths": {"type": "array"}}},
    "state_set": {"type": "object", "additionalProperties": false, "required": ["half_widths"],
                  "properties": {"half_widths": {"type": "array"}}},
    "levels": {"type": "array", "minItems": 2, "items": {"type": "object"}},
    "secondary": {"type": "object"},
    "resolve_trigger": {"enum": ["tube-exit", "paper"]}
  }})JSON");
  return s;
}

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

// A box {lower <= x <= upper}; `unbounded`: entries may be "inf"/"-inf".
Polytope readBox(const Json& j, const std::string& p, Index n, bool unbounded) {
  const VectorXd lo = unbounded ? readBoundVector(j.at("lower"), ptr(p, "lower"), n) : readVector(j.at("lower"), ptr(p, "lower"), n);
  const VectorXd hi = unbounded ? readBoundVector(j.at("upper"), ptr(p, "upper"), n) : readVector(j.at("upper"), ptr(p, "upper"), n);
  for (Index i = 0; i < n; ++i) {
    const auto k = static_cast<size_t>(i);
    // a lower bound of +inf (or an upper one of -inf) is an empty set, not an unbounded coordinate
    if (lo(i) == std::numeric_limits<double>::infinity()) throw ConfigError(ptr(ptr(p, "lower"), k), "a lower bound may be \"-inf\", not \"inf\"");
    if (hi(i) == -std::numeric_limits<double>::infinity()) throw ConfigError(ptr(ptr(p, "upper"), k), "an upper bound may be \"inf\", not \"-inf\"");
    if (lo(i) > hi(i)) throw ConfigError(ptr(ptr(p, "lower"), k), "lower bound exceeds the upper bound");
  }
  return Polytope::box(lo, hi);
}

// "[l1, l2] .. [u1, u2]" of a set's bounding box, for messages
std::string boxString(const Polytope& P) {
  const auto bb = P.boundingBox();
  std::ostringstream os;
  os.precision(4);
  os << "[" << bb.first.transpose().format(Eigen::IOFormat(4, Eigen::DontAlignCols, ", ", ", ")) << "] .. ["
     << bb.second.transpose().format(Eigen::IOFormat(4, Eigen::DontAlignCols, ", ", ", ")) << "]";
  return os.str();
}

Json boxJson(const Polytope& P) {
  if (P.isEmpty()) return {{"empty", true}};
  const auto bb = P.boundingBox();
  return {{"lower", std::vector<double>(bb.first.data(), bb.first.data() + bb.first.size())},
          {"upper", std::vector<double>(bb.second.data(), bb.second.data() + bb.second.size())},
          {"facets", P.numConstraints()}};
}

std::string vectorString(const VectorXd& v) {
  std::ostringstream os;
  os.precision(4);
  os << "[" << v.transpose().format(Eigen::IOFormat(4, Eigen::DontAlignCols, ", ", ", ")) << "]";
  return os.str();
}

Json matrixJson(const MatrixXd& M) {
  Json rows = Json::array();
  for (Index i = 0; i < M.rows(); ++i) {
    Json r = Json::array();
    for (Index j = 0; j < M.cols(); ++j) r.push_back(M(i, j));
    rows.push_back(r);
  }
  return rows;
}

Json verticesJson(const Polytope& P) {
  if (P.dim() != 2 || P.isEmpty()) return Json::array();
  try {
    return matrixJson(P.vertices2dOrdered().transpose());
  } catch (const std::exception&) {
    return Json::array();
  }
}

// 2-D projections of a set onto every pair of coordinates (i < j), for plots of systems with more than
// two states: the polygon bounded by the supporting lines in 48 directions of the pair's plane (an
// outer approximation that converges to the projection), as {"i,j": [[a, b], ...]}.
Json projectionsJson(const Polytope& P) {
  const Index n = P.dim();
  Json out = Json::object();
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
      Json poly = Json::array();
      for (int k = 0; k < kDirections; ++k) {  // corner of the lines of directions k and k+1
        const int k2 = (k + 1) % kDirections;
        Eigen::Matrix2d M;
        M << D(k, i), D(k, j), D(k2, i), D(k2, j);
        const Eigen::Vector2d c = M.inverse() * Eigen::Vector2d(h(k), h(k2));
        poly.push_back({c(0), c(1)});
      }
      out[std::to_string(i) + "," + std::to_string(j)] = poly;
    }
  return out;
}

// The plugin named by j[key] ("plugin", "designer") with its options j["options"], where j is at
// pointer p; a plugin that is not found is an error at the name's pointer.
template <class Interface>
std::shared_ptr<Interface> createPlugin(const plugin::Registry& registry, const Json& j, const std::string& key, const std::string& p) {
  try {
    return registry.create<Interface>(j.at(key).get<std::string>(), j.value("options", Json::object()), ptr(p, "options"));
  } catch (const plugin::PluginNotFound& e) {
    throw ConfigError(ptr(p, key), e.what());
  }
}

struct Below {  // what a level inherits from the level below (the system for the Child)
  Polytope X, V;
  std::shared_ptr<const model::Model> model;  ///< what the nominal below follows (the plant for the Child)
};

// Half widths of a symmetric box (state_set, input_set, a box terminal set): n finite entries >= 0.
VectorXd readHalfWidths(const Json& j, const std::string& p, Index n) {
  const VectorXd hw = readVector(j, p, n);
  for (Index i = 0; i < n; ++i)
    if (hw(i) < 0) {
      std::ostringstream os;
      os << "a half width must be >= 0, got " << hw(i);
      throw ConfigError(ptr(p, static_cast<size_t>(i)), os.str());
    }
  return hw;
}

// A gain as the file gives it: the matrix, or the weights of an LQR design made in phase 2.
struct GainDraft {
  std::string pointer, what;
  std::optional<MatrixXd> K;
  MatrixXd Q, R;
};

// A level as read from the file (phase 1), with what its sets are built from (phase 2).
struct LevelDraft {
  hierarchy::LevelSpec spec;  // model, sizes, horizons, target and steady input, solver
  std::string pointer;
  bool isChild = false, needTerminal = false;
  MatrixXd A, B;  // the design model: the model's (A, B), or its linearisation at the target
  std::shared_ptr<tube::TubeDesigner> designer;
  std::string designerName;
  Json tubeJson, modelJson;  // the level's "tube" and "model" (model_error and the shared-design key)
  std::optional<VectorXd> stateSet, inputSet;  // half widths of state_set, input_set
  std::string terminalKind;
  bool terminalSymmetric = false;
  int terminalMaxIterations = 500;
  std::optional<VectorXd> terminalHalfWidths;
  GainDraft ancillary;
  std::optional<GainDraft> terminalGain;  // none: the LQR gain for the cost's Q and R
  std::optional<MatrixXd> terminalCost;
};

struct ControllerDraft {
  std::string name, type, pointer;
  std::vector<LevelDraft> levels;  // Child first (a tmpc: its one level)
  std::optional<LevelDraft> secondary;
  std::string trigger;
};

class Builder {
 public:
  explicit Builder(Setup& s) : s_(s) {}

  // Linear prediction model (A, B) of a model: its structure, else its linearisation at r.
  static std::pair<MatrixXd, MatrixXd> predictionModel(const model::Model& m, const VectorXd& r, const VectorXd& vss) {
    if (auto st = m.structure()) return {st->A, st->B};
    return m.linearize(r, vss);
  }

  // Phase 1 of a gain: a matrix K (shape; A + B K must be Schur), or what an LQR design needs
  // ("lqr": the cost's Q and R; {"lqr": {"Q", "R"}}: shapes, R positive definite).
  GainDraft readGain(const Json& j, const std::string& p, const MatrixXd& A, const MatrixXd& B, const std::string& what) {
    GainDraft g;
    g.pointer = p;
    g.what = what;
    if (j.is_string()) {
      if (j.get<std::string>() != "lqr") throw ConfigError(p, "expected \"lqr\" or an object {\"K\": ...} / {\"lqr\": {...}}");
      g.Q = s_.system.Q;
      g.R = s_.system.R;
    } else if (j.contains("K")) {
      g.K = readMatrix(j["K"], ptr(p, "K"), B.cols(), A.rows());
      checkStabilising(*g.K, A, B, what, ptr(p, "K"));
    } else if (j.contains("lqr")) {
      const std::string lp = ptr(p, "lqr");
      g.pointer = lp;
      g.Q = readMatrix(j["lqr"].at("Q"), ptr(lp, "Q"), A.rows(), A.rows());
      g.R = readMatrix(j["lqr"].at("R"), ptr(lp, "R"), B.cols(), B.cols());
      if (Eigen::LLT<MatrixXd>(g.R).info() != Eigen::Success) throw ConfigError(ptr(lp, "R"), "R must be symmetric positive definite");
    } else {
      throw ConfigError(p, "expected {\"K\": [[...]]} or {\"lqr\": {\"Q\": ..., \"R\": ...}}");
    }
    return g;
  }

  // Phase 2 of a gain: the LQR design (a Riccati equation), if the file asks for one.
  static MatrixXd designGain(const GainDraft& g, const MatrixXd& A, const MatrixXd& B) {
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

  static void checkStabilising(const MatrixXd& K, const MatrixXd& A, const MatrixXd& B, const std::string& what, const std::string& p) {
    const double rho = control::spectralRadius(A + B * K);
    if (!(rho < 1.0)) {
      std::ostringstream os;
      os << what << " does not stabilise the level's model: spectral radius of A + B K is " << rho
         << " (pcmpc's convention is u = v + K (x - z); MATLAB's dlqr gain K enters here as -K)";
      throw ConfigError(p, os.str());
    }
  }

  // Sample points of a box: a grid for n <= 3, random points otherwise (deterministic).
  static std::vector<VectorXd> boxSamples(const Polytope& P) {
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
  static void checkCompensation(const hierarchy::LevelSpec& s, const MatrixXd& B, const Polytope& X, const std::string& p) {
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
  static VectorXd compensationInputBound(const hierarchy::LevelSpec& s, const Polytope& X) {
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

  // LP certificate of the tube (A_K E (+) W subset E) and whether the level's guarantees hold;
  // a tube without one is a warning (an error under validate --strict).
  // Tube for the nonlinear error dynamics (tube/model_error.hpp): the designer is run for
  // W (+) R, R the box of the sampled model-error bound, until R stops growing (fixed point: R
  // depends on E's size for a Child, on the region E lets the level below reach for a Parent).
  template <class Design>
  tube::Tube designWithModelError(const hierarchy::LevelSpec& s, const tube::TubeContext& ctx, const Json& tj, const Below& below,
                                  bool isChild, const std::optional<Polytope>& stateSet, const std::string& name, const std::string& p,
                                  Design&& design) {
    const Json& o = tj["model_error"];
    const std::string op = ptr(p, "model_error");
    tube::SamplingOptions so;
    so.samples = o.value("samples", 4000);
    so.seed = o.value("seed", 1);
    const double margin = o.value("margin", 1.1);
    const int maxIt = o.value("max_iterations", 50);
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
    tube::Tube t;
    VectorXd r = margin * base, h = VectorXd::Zero(n + m);
    int it = 0;
    bool settled = false;
    for (; it < maxIt && !settled; ++it) {
      tube::TubeContext c = ctx;
      c.W = ctx.W.minkowskiSum(Polytope::symmetricBox(r));  // paper's W, enlarged by the model error
      t = design(c);
      h = widths(t);
      VectorXd rNext;
      if (isChild) {
        if (!s.linear)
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
    // one more design for the settled bound itself, so that E is made for exactly the W (+) R its
    // certificate is checked against
    {
      tube::TubeContext c = ctx;
      c.W = ctx.W.minkowskiSum(Polytope::symmetricBox(r));
      t = design(c);
      t.disturbance = c.W;
    }
    t.modelErrorBounded = true;
    t.report["model_error"] = {{"method", isChild ? "sampled Jacobian deviation |J - [A B]| over X x U, mean-value bound M [|e|; |K e|]"
                                                  : "sampled difference between the model below and this level's prediction"},
                               {"bound", "sampled"},
                               {"samples", so.samples},
                               {"seed", so.seed},
                               {"margin", margin},
                               {"designs", it + 1},
                               {"half_widths", std::vector<double>(r.data(), r.data() + n)}};
    if (isChild && !s.linear) t.report["model_error"]["jacobian_deviation"] = matrixJson(M);
    spdlog::info("{}: model-error bound {} after {} designs", name, vectorString(r), it + 1);
    return t;
  }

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
    t.guaranteed = why.str().empty();
    t.guaranteeNote = why.str();
    t.report["certificate"] = {{"robustly_invariant", t.certificate.robustlyInvariant},
                               {"facets", t.certificate.facets},
                               {"failing_facets", t.certificate.failingFacets},
                               {"worst_excess", t.certificate.worstExcess},
                               {"seconds", t.certificate.seconds},
                               {"guaranteed", t.guaranteed}};
    if (!t.guaranteed) {
      t.report["certificate"]["why_not"] = t.guaranteeNote;
      s_.warnings.push_back(name + " (" + p + "): tube guarantees do not hold: " + t.guaranteeNote);
    }
  }

  // Phase 1 of a level: every read and check that needs no design (the model, sizes, horizons,
  // the target, gains, the plugins' options). Errors name their pointer; nothing is designed or
  // solved (LQR gains, tubes and sets are phase 2).
  LevelDraft readLevel(const Json& j, const std::string& p, const std::string& name, bool isChild, bool needTerminal) {
    validate(j, levelSchema(), p);
    LevelDraft d;
    d.pointer = p;
    d.isChild = isChild;
    d.needTerminal = needTerminal;
    hierarchy::LevelSpec& s = d.spec;
    s.name = name;
    const System& sys = s_.system;
    // model
    if (j.contains("model")) {
      const std::string plugin = j["model"].at("plugin").get<std::string>();
      s.model = std::make_shared<model::CheckedModel>(
          createPlugin<model::Model>(*s_.registry, j["model"], "plugin", ptr(p, "model")),
          "model plugin '" + plugin + "' (" + ptr(p, "model") + ")");
    } else if (isChild) {
      s.model = sys.model;
    } else {
      // a Parent without its own model predicts with the system's linear part (A, B)
      const auto st = sys.model->structure();
      if (!st) throw ConfigError(ptr(p, "model"), "the system model has no linear structure (A, B); give the Parent a model");
      s.model = std::make_shared<model::LinearModel>(st->A, st->B, "linear part of " + sys.model->name(), sys.model->samplingTime());
    }
    const Index n = s.model->nx(), m = s.model->nu();
    if (n != sys.model->nx() || m != sys.model->nu())
      throw ConfigError(ptr(p, "model"), "model '" + s.model->name() + "' has " + std::to_string(n) + " states and " +
                                             std::to_string(m) + " inputs; the system has " + std::to_string(sys.model->nx()) +
                                             " and " + std::to_string(sys.model->nu()));
    const auto st = s.model->structure();
    s.linear = st && st->linear;
    s.horizon = readInt(j.value("horizon", Json(10)), ptr(p, "horizon"), 1);
    s.blocking = readInt(j.value("blocking", Json(1)), ptr(p, "blocking"), 1);
    s.updateEvery = readInt(j.value("update_every", Json(1)), ptr(p, "update_every"), 1);
    s.target = j.contains("target") ? readVector(j["target"], ptr(p, "target"), n) : VectorXd::Zero(n);
    s.Q = sys.Q;
    s.R = sys.R;
    // steady input at the target: (A - I) r + B v = 0 (least squares), checked on the real model
    {
      const auto [A0, B0] = predictionModel(*s.model, s.target, VectorXd::Zero(m));
      s.vss = B0.completeOrthogonalDecomposition().solve(VectorXd(s.target - A0 * s.target));
      const VectorXd res = s.model->step(s.target, s.vss) - s.target;
      if (!(res.lpNorm<Eigen::Infinity>() <= 1e-8 * (1 + s.target.lpNorm<Eigen::Infinity>())))
        throw ConfigError(ptr(p, "target"), "the target is not a steady state of model '" + s.model->name() +
                                                "' (no input keeps it there)");
    }
    std::tie(d.A, d.B) = s.linear ? std::make_pair(st->A, st->B) : s.model->linearize(s.target, s.vss);
    if (s.linear) {
      s.A = d.A;
      s.B = d.B;
    }
    // ancillary gain
    if (!j.contains("ancillary")) throw ConfigError(ptr(p, "ancillary"), "required key is missing (give {\"K\": ...} or {\"lqr\": ...})");
    d.ancillary = readGain(j["ancillary"], ptr(p, "ancillary"), d.A, d.B, "the ancillary gain");
    if (j["ancillary"].value("compensate", false)) {  // checked on samples of the state set in buildLevel
      s.compensate = true;
      s.Ac = d.A;
      s.Bpinv = d.B.completeOrthogonalDecomposition().pseudoInverse();
    }
    // tube designer: created (its options checked), the tube is designed in buildLevel
    const Json tj = j.value("tube", Json{{"designer", "mrpi-outer"}});
    d.designerName = tj.at("designer").get<std::string>();
    if (tj.contains("model_error")) {  // what the sampled bound does not cover (designWithModelError)
      const std::string op = ptr(ptr(p, "tube"), "model_error");
      if (tj.value("options", Json::object()).contains("disturbance"))
        throw ConfigError(ptr(ptr(ptr(p, "tube"), "options"), "disturbance"),
                          "model_error computes the disturbance the tube rejects; remove this one");
      if (!isChild && !s.linear)
        throw ConfigError(op, "a Parent's model-error bound is for a linear prediction (the Parent's own model is nonlinear here); "
                              "give the Parent a linear model or none");
      if (s.compensate)
        throw ConfigError(op, "model_error and ancillary.compensate do not combine (the compensated law's input is not v + K e); "
                              "use one of them");
    }
    d.designer = createPlugin<tube::TubeDesigner>(*s_.registry, tj, "designer", ptr(p, "tube"));
    if (j.contains("state_set"))
      d.stateSet = readHalfWidths(j["state_set"].at("half_widths"), ptr(ptr(p, "state_set"), "half_widths"), n);
    if (j.contains("input_set"))
      d.inputSet = readHalfWidths(j["input_set"].at("half_widths"), ptr(ptr(p, "input_set"), "half_widths"), m);
    // terminal set and cost
    const Json term = j.value("terminal", Json::object());
    const std::string tp = ptr(p, "terminal");
    d.terminalKind = term.value("set", needTerminal ? "max-invariant" : "none");
    d.terminalSymmetric = term.value("symmetric", false);
    d.terminalMaxIterations = term.value("max_iterations", 500);
    if (term.contains("gain")) d.terminalGain = readGain(term["gain"], ptr(tp, "gain"), d.A, d.B, "the terminal gain");
    if (d.terminalKind == "box") {
      if (!term.contains("half_widths")) throw ConfigError(ptr(tp, "half_widths"), "required for a box terminal set");
      d.terminalHalfWidths = readHalfWidths(term["half_widths"], ptr(tp, "half_widths"), n);
    }
    if (needTerminal && d.terminalKind == "none") throw ConfigError(ptr(tp, "set"), "this level is a top level and needs a terminal set");
    if (term.contains("cost")) d.terminalCost = readMatrix(term["cost"], ptr(tp, "cost"), n, n);
    // solver: created (its options checked)
    s.rowScreening = j.value("row_screening", true);
    s.deadlineMs = j.value("deadline_ms", 0.0);
    if (j.contains("async")) {
      const Json& a = j["async"];
      s.asyncDelay = a["delay"].get<int>();
      s.asyncBudgetMs = a.value("budget_ms", 0.0);
      s.asyncWait = a.value("wait", true);
    }
    Json sj = j.value("solver", Json{{"plugin", s.linear ? "auto" : "ipopt"}});
    const std::string sp = ptr(p, "solver");
    if (sj.is_object() && sj.value("plugin", "") == "auto") {
      // "auto": the condensed dense solver for small problems, the stage-structured one for long
      // horizons and rich corridors (hierarchy::kSparseAbove*; docs/json-reference.md)
      if (!s.linear) throw ConfigError(ptr(sp, "plugin"), "\"auto\" chooses between QP solvers; a nonlinear level needs an nlp_solver plugin (e.g. \"ipopt\" or \"sqp\")");
      if (sj.contains("options")) throw ConfigError(ptr(sp, "options"), "\"auto\" takes no options; name the plugin (\"dense-active-set\" or \"sparse-ipm\") to set its options");
      const Json large{{"plugin", "sparse-ipm"}};
      s.qpLarge = createPlugin<solver::QpSolver>(*s_.registry, large, "plugin", sp);
      const auto registry = s_.registry;
      const std::string op = ptr(sp, "options");
      s.makeQpLarge = [registry, op] { return registry->create<solver::QpSolver>("sparse-ipm", Json::object(), op); };
      sj = Json{{"plugin", "dense-active-set"}};
    }
    if (s.linear)
      s.qp = createPlugin<solver::QpSolver>(*s_.registry, sj, "plugin", sp);
    else
      s.nlp = createPlugin<solver::NlpSolver>(*s_.registry, sj, "plugin", sp);
    {
      // the factory makes the replicas' solvers (one per Monte Carlo thread) from the same plugin and options
      const auto registry = s_.registry;
      const std::string plugin = sj.at("plugin").get<std::string>(), op = ptr(sp, "options");
      const Json options = sj.value("options", Json::object());
      if (s.linear)
        s.makeQp = [registry, plugin, options, op] { return registry->create<solver::QpSolver>(plugin, options, op); };
      else
        s.makeNlp = [registry, plugin, options, op] { return registry->create<solver::NlpSolver>(plugin, options, op); };
    }
    d.tubeJson = tj;
    d.modelJson = j.value("model", Json());
    return d;
  }

  // Phase 2 of a level: its LQR gains, tube, certificate, tightened sets, terminal set and cost,
  // and the compensation check (samples of the model over the state set), on the sets of the
  // level below.
  hierarchy::LevelSpec buildLevel(LevelDraft& d, const Below& below, Json& report) {
    hierarchy::LevelSpec s = std::move(d.spec);
    const std::string& p = d.pointer;
    const std::string& name = s.name;
    const MatrixXd& A = d.A;
    const MatrixXd& B = d.B;
    const Index n = s.model->nx(), m = s.model->nu();
    const System& sys = s_.system;
    s.K = designGain(d.ancillary, A, B);
    if (s.compensate) checkCompensation(s, B, below.X, ptr(ptr(p, "ancillary"), "compensate"));
    // tube
    const bool isChild = d.isChild;
    const Json& tj = d.tubeJson;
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
    Json key = {{"tube", tj}, {"A", matrixJson(ctx.A)}, {"B", matrixJson(ctx.B)}, {"K", matrixJson(ctx.K)},
                {"W", {matrixJson(ctx.W.H()), matrixJson(ctx.W.h())}}, {"child", isChild}};
    if (tj.contains("model_error"))  // the model-error bound also depends on the models and the sets below
      key["below"] = {matrixJson(below.X.H()), matrixJson(below.X.h()), matrixJson(below.V.H()), matrixJson(below.V.h()),
                      isChild ? Json("system") : Json(reinterpret_cast<std::uintptr_t>(below.model.get())), d.modelJson,
                      d.stateSet ? Json(std::vector<double>(d.stateSet->data(), d.stateSet->data() + n)) : Json()};
    const std::string tubeKey = key.dump();
    if (const auto it = tubes_.find(tubeKey); it != tubes_.end()) {
      s.tube = it->second;
      s.tube.report["same_as"] = it->second.report.value("designed_for", std::string());
    } else if (tj.contains("model_error")) {
      std::optional<Polytope> stateSet;
      if (d.stateSet) stateSet = Polytope::symmetricBox(*d.stateSet);
      s.tube = designWithModelError(s, ctx, tj, below, isChild, stateSet, name, ptr(p, "tube"), design);
    } else {
      s.tube = design(ctx);
    }
    s.initialStateInX = s.tube.modelErrorBounded;  // the bound holds along z_0 -> x (LevelSpec)
    if (!tubes_.count(tubeKey)) {
      s.tube.report["designed_for"] = name;
      tubes_.emplace(tubeKey, s.tube);
    }
    certifyTube(s, ctx, A, B, isChild, name, ptr(p, "tube"));
    stage.emplace(name + ": tightened sets X (-) E, V (-) K E");
    // tightened sets: X_l = X_{l-1} (-) E_l, V_l = V_{l-1} (-) K_l E_l (paper eqs. state, input)
    s.X = below.X.pontryagin(*s.tube.support);
    if (d.stateSet) {
      // a smaller nominal state set than X (-) E (e.g. the domain where a Parent's model error holds)
      const Polytope given = Polytope::symmetricBox(*d.stateSet);
      if (!s.X.contains(given, 1e-9))
        throw ConfigError(ptr(p, "state_set"), "must lie inside the tightened state set X (-) E");
      s.X = given;
    }
    if (s.X.isEmpty())
      throw ConfigError(ptr(p, "tube"), "the tightened state set X (-) E is empty: the tube is too large for the state constraints (tube E: box " +
                                            boxString(s.tube.polytope) + ", " + std::to_string(s.tube.polytope.numConstraints()) +
                                            " facets; the state set it must fit in: box " + boxString(below.X) + ")");
    Json compensationBound;
    if (s.compensate) {
      // V = V_below (-) {K e - B^+ (g(z + e) - g(z))}: the box of that set, sampled, plus 2 %
      const VectorXd b = compensationInputBound(s, below.X);
      compensationBound = std::vector<double>(b.data(), b.data() + b.size());
      s.V = below.V.pontryagin(Polytope::symmetricBox(1.02 * b));
    } else {
      s.V = below.V.pontryagin(ImageSupport(s.K, s.tube.support));
    }
    if (d.inputSet) {
      const Polytope given = Polytope::symmetricBox(*d.inputSet);
      if (!s.V.contains(given, 1e-9))
      {
        s_.warnings.push_back(name + ": input_set is larger than U (-) K E; the actual input may leave U");
        if (s.tube.modelErrorBounded && s.tube.guaranteed) {  // the model-error bound was sampled over U
          s.tube.guaranteed = false;
          s.tube.guaranteeNote = "input_set is larger than U (-) K E, so the input may leave U, where the model-error bound was sampled";
          s.tube.report["certificate"]["guaranteed"] = false;
          s.tube.report["certificate"]["why_not"] = s.tube.guaranteeNote;
        }
      }
      s.V = given;
    }
    if (s.V.isEmpty())
      throw ConfigError(ptr(p, "tube"), "the tightened input set V (-) K E is empty: K E does not fit in the input constraints (input set: box " +
                                            boxString(below.V) + ")");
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
    if (d.terminalKind == "max-invariant") {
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
    } else if (d.terminalKind == "box") {
      s.terminal = Polytope::symmetricBox(*d.terminalHalfWidths).translate(s.target);
    } else if (d.terminalKind == "point") {
      s.terminal = Polytope::point(s.target);
    }
    if (s.terminal && s.terminal->isEmpty()) throw ConfigError(tp, "the terminal set is empty");
    s.P = d.terminalCost ? *d.terminalCost : control::terminalCost(A, B, s.Kf, s.Q, s.R);
    stage.reset();
    // report
    report = {{"name", name},
              {"model", s.model->name()},
              {"linear", s.linear},
              {"horizon", s.horizon},
              {"blocking", s.blocking},
              {"update_every", s.updateEvery},
              {"target", std::vector<double>(s.target.data(), s.target.data() + n)},
              {"K", matrixJson(s.K)},
              {"K_terminal", matrixJson(s.Kf)},
              {"P", matrixJson(s.P)},
              {"tube", s.tube.report},
              {"tube_box", boxJson(s.tube.polytope)},
              {"tube_support", {{"max_abs_e", Json::array()}, {"max_abs_Ke", Json::array()}}},
              {"tube_vertices", verticesJson(s.tube.polytope)},
              {"tube_projections", projectionsJson(s.tube.polytope)},
              {"tightened_state_box", boxJson(s.X)},
              {"tightened_input_box", boxJson(s.V)}};
    for (Index i = 0; i < n; ++i)
      report["tube_support"]["max_abs_e"].push_back(std::max(s.tube.support->support(VectorXd::Unit(n, i)),
                                                             s.tube.support->support(-VectorXd::Unit(n, i))));
    for (Index i = 0; i < m; ++i)
      report["tube_support"]["max_abs_Ke"].push_back(s.tube.support->support(s.K.row(i).transpose()));
    if (s.compensate) report["compensated_ancillary_input_bound"] = compensationBound;  // sampled max |u - v|
    if (s.terminal) {
      report["terminal_box"] = boxJson(*s.terminal);
      report["terminal_vertices"] = verticesJson(*s.terminal);
    }
    return s;
  }

  // The MPC problem of a linear level as a top level, for ray shooting and controllable sets.
  static sets::LinearMpcSpec mpcSpec(const hierarchy::LevelSpec& s, bool withTube) {
    sets::LinearMpcSpec spec;
    spec.A = s.A;
    spec.B = s.B;
    spec.horizon = s.horizon;
    spec.blocking = s.blocking;
    spec.stateSet = s.X;
    spec.inputSet = s.V;
    spec.terminalSet = s.terminal;
    if (withTube) spec.initialTube = s.tube.polytope;
    return spec;
  }

  // Phase 1 of a controller: its levels (Child first), the secondary and the stack's start-up rules.
  ControllerDraft readController(const std::string& name, const Json& c, const std::string& p) {
    validate(c, levelSchema(), p);
    ControllerDraft d;
    d.name = name;
    d.pointer = p;
    d.type = c.value("type", "tmpc");
    if (d.type == "tmpc") {
      if (c.contains("levels") || c.contains("secondary")) throw ConfigError(ptr(p, "levels"), "a tmpc controller has no levels (use \"type\": \"stack\")");
      d.levels.push_back(readLevel(c, p, name, true, true));
      if (d.levels.front().spec.asyncDelay > 0) throw ConfigError(ptr(p, "async"), "only a Parent of a stack can be asynchronous");
      return d;
    }
    if (!c.contains("levels")) throw ConfigError(ptr(p, "levels"), "required key is missing");
    const Json& L = c["levels"];
    const std::string lp = ptr(p, "levels");
    const size_t nl = L.size();
    for (size_t i = 0; i < nl; ++i) {
      validate(L[i], levelSchema(), ptr(lp, i));  // "role" must be a string before it is compared
      const std::string want = i + 1 == nl ? "child" : "parent";
      if (L[i].value("role", want) != want)
        throw ConfigError(ptr(ptr(lp, i), "role"), "levels are listed from the top Parent down to the Child: expected \"" + want + "\"");
    }
    for (size_t idx = nl; idx-- > 0;) {  // Child first: tightening runs upwards
      const bool isChild = idx + 1 == nl;
      const int levelNo = static_cast<int>(nl - 1 - idx);
      const std::string lname = name + "/" + (isChild ? std::string("child") : "parent " + std::to_string(levelNo));
      d.levels.push_back(readLevel(L[idx], ptr(lp, idx), lname, isChild, idx == 0));
    }
    // secondary: a short tube MPC on the Child's model with a terminal set
    const Json sec = c.value("secondary", Json::object());
    const std::string secp = ptr(p, "secondary");
    Json secLevel = L[nl - 1];
    secLevel.erase("role");
    secLevel.erase("update_every");
    secLevel.erase("blocking");
    const Json& props = levelSchema()["properties"];
    for (auto it = sec.begin(); it != sec.end(); ++it) {
      if (it.key() != "horizon" && it.key() != "terminal" && it.key() != "solver" && it.key() != "input_set" && it.key() != "deadline_ms")
        throw ConfigError(ptr(secp, it.key()), "unknown key (known keys: horizon, terminal, solver, input_set)");
      validate(it.value(), props[it.key()], ptr(secp, it.key()));  // before "terminal" is looked into
      secLevel[it.key()] = it.value();
    }
    if (!secLevel.contains("terminal") || !secLevel["terminal"].contains("set"))
      secLevel["terminal"]["set"] = "max-invariant";
    d.secondary = readLevel(secLevel, secp, name + "/secondary", true, true);
    // start-up rules between consecutive levels
    for (size_t l = 1; l < d.levels.size(); ++l) {
      const auto& up = d.levels[l].spec;
      const auto& low = d.levels[l - 1].spec;
      const std::string upPtr = d.levels[l].pointer;
      if (up.updateEvery >= up.horizon - low.horizon)
        throw ConfigError(ptr(upPtr, "update_every"), "must be below N_parent - N_child = " + std::to_string(up.horizon) + " - " +
                                                          std::to_string(low.horizon) + " = " + std::to_string(up.horizon - low.horizon) +
                                                          " so the Parent's corridor covers the level below until its next solve");
      if (up.asyncDelay > 0) {  // DESIGN section 8: 1 <= d <= M, top Parent of a bi-level stack
        const std::string ap = ptr(upPtr, "async");
        if (d.levels.size() != 2)
          throw ConfigError(ap, "an asynchronous Parent is supported on the top Parent of a bi-level stack (this stack has " +
                                    std::to_string(d.levels.size()) + " levels)");
        if (up.asyncDelay > up.updateEvery)
          throw ConfigError(ptr(ap, "delay"), "must be at most update_every = " + std::to_string(up.updateEvery) +
                                                  " (one plan in flight at a time)");
        if (!up.linear) throw ConfigError(ap, "an asynchronous Parent must be a linear level");
        if (up.qp && up.qp->staged())
          throw ConfigError(ptr(upPtr, "solver"), "an asynchronous Parent's fixed initial state is an equality of the condensed QP: use "
                                                  "\"dense-active-set\", \"ipopt\" or \"auto\", not '" + up.qp->name() + "'");
      }
      if (low.asyncDelay > 0) throw ConfigError(ptr(d.levels[l - 1].pointer, "async"), "only a Parent can be asynchronous");
      if (up.updateEvery % low.updateEvery != 0)
        throw ConfigError(ptr(upPtr, "update_every"), "update periods must nest: a multiple of the level below's (" +
                                                          std::to_string(low.updateEvery) + ")");
    }
    d.trigger = c.value("resolve_trigger", std::string("tube-exit"));
    const std::string tp = ptr(p, "resolve_trigger");
    if (d.trigger == "paper") {
      if (d.levels.back().spec.asyncDelay > 0)
        throw ConfigError(tp, "\"paper\" re-solves the Parent whenever x_k leaves the Child's reach; with an asynchronous Parent use \"tube-exit\"");
      if (!d.levels.front().spec.linear) throw ConfigError(tp, "\"paper\" needs a linear Child (its reach is an LP); use \"tube-exit\"");
    } else if (d.trigger != "tube-exit") {
      throw ConfigError(tp, "unknown trigger '" + d.trigger + "' (\"tube-exit\" or \"paper\")");
    }
    return d;
  }

  // Phase 2 of a controller: the sets of every level (Child first), the secondary, the design
  // checks, ray shooting along x0 and the controllable sets for plots.
  ControllerSetup buildController(ControllerDraft& d) {
    const std::string& name = d.name;
    ControllerSetup cs;
    cs.name = name;
    Json report = {{"controller", name}, {"type", d.type}, {"levels", Json::array()}};
    const Below sysBelow{s_.system.X, s_.system.U, s_.system.model};
    if (d.type == "tmpc") {
      Json lr;
      hierarchy::LevelSpec spec = buildLevel(d.levels.front(), sysBelow, lr);
      report["levels"].push_back(lr);
      if (spec.linear) {
        report["ray_distance"] = rayFrom(spec);
        report["controllable_set_vertices"] = controllableVertices(spec, spec.terminal);
      }
      cs.controller = std::make_unique<hierarchy::StackController>(name, std::vector<hierarchy::LevelSpec>{std::move(spec)}, std::nullopt);
    } else {
      std::vector<hierarchy::LevelSpec> specs;
      std::vector<Json> reports;
      Below below = sysBelow;
      for (LevelDraft& ld : d.levels) {  // Child first: tightening runs upwards
        Json lr;
        specs.push_back(buildLevel(ld, below, lr));
        reports.push_back(lr);
        below = Below{specs.back().X, specs.back().V, specs.back().model};
      }
      Json sr;
      hierarchy::LevelSpec secSpec = buildLevel(*d.secondary, sysBelow, sr);
      // the Child as a top level uses the secondary's terminal set (for the design checks)
      specs.front().terminal = secSpec.terminal;
      // start-up checks
      for (size_t l = 1; l < specs.size(); ++l) {
        const auto& up = specs[l];
        const util::ProgressStage ep(up.name + ": hand-over check (paper eq. EP_stability)");
        reports[l]["ep_stability"] = epStability(up, l == 1 ? secSpec : specs[l - 1]);
        if (!reports[l]["ep_stability"].value("shown", false))
          s_.warnings.push_back(up.name + ": could not show E subset of the controllable set of the controller that takes over (paper eq. EP_stability): " +
                                reports[l]["ep_stability"].value("reason", std::string()));
      }
      if (specs.back().linear) {
        report["ray_distance"] = rayFrom(specs.back());
        report["controllable_set_vertices"] = controllableVertices(specs.back(), specs.back().terminal);
      }
      if (specs.front().linear) report["child_controllable_set_vertices"] = controllableVertices(specs.front(), secSpec.terminal, false);
      for (auto it = reports.rbegin(); it != reports.rend(); ++it) report["levels"].push_back(*it);
      report["secondary"] = sr;
      std::function<bool(const VectorXd&)> reaches;
      if (d.trigger == "paper") {
        // paper section C-MPC: the Parent is re-solved when x_k is outside Z^C_N (+) E^C, the set of
        // states from which the Child alone (its horizon, sets and the secondary's terminal set)
        // reaches the terminal region: one feasibility LP per step (linear Childs)
        sets::LinearMpcSpec reach = mpcSpec(specs.front(), true);
        reach.terminalSet = secSpec.terminal;
        reaches = [reach](const VectorXd& x) { return sets::rayShoot(reach, x, VectorXd::Zero(x.size()), 1.0).feasible; };
      }
      report["resolve_trigger"] = d.trigger;
      cs.controller = std::make_unique<hierarchy::StackController>(name, std::move(specs), std::move(secSpec));
      if (reaches) cs.controller->setPaperTrigger(std::move(reaches));
    }
    cs.sets = report;
    return cs;
  }

  // Phase 1 of every controller (or of those named in `only`): every error of the file that needs
  // no design comes before the first gain, tube or set is computed.
  std::vector<ControllerDraft> readControllers(const Json& cfg, const std::vector<std::string>& only) {
    std::vector<ControllerDraft> drafts;
    for (const auto& name : only)
      if (!cfg["controllers"].contains(name)) {
        std::string have;
        for (auto it = cfg["controllers"].begin(); it != cfg["controllers"].end(); ++it) have += (have.empty() ? "" : ", ") + it.key();
        throw ConfigError("/controllers", "no controller named '" + name + "'; this file has: " + (have.empty() ? "none" : have));
      }
    for (auto it = cfg["controllers"].begin(); it != cfg["controllers"].end(); ++it) {
      if (!only.empty() && std::find(only.begin(), only.end(), it.key()) == only.end()) continue;
      drafts.push_back(readController(it.key(), it.value(), ptr("/controllers", it.key())));
    }
    if (drafts.empty()) throw ConfigError("/controllers", "no controller to run");
    return drafts;
  }

  // Vertices of the set of initial states from which the level's problem (as a top level, with its
  // initial tube) is feasible: 2-D linear levels only, for plots (paper Fig. reach).
  static Json controllableVertices(const hierarchy::LevelSpec& top, const std::optional<Polytope>& terminal, bool withTube = true) {
    if (top.A.rows() != 2 || !terminal) return Json::array();
    const util::ProgressStage stage(top.name + ": feasible region's vertices (for plots)");
    sets::LinearMpcSpec spec = mpcSpec(top, withTube);
    spec.terminalSet = terminal;
    try {
      return verticesJson(sets::controllableSet(spec));
    } catch (const std::exception& e) {
      spdlog::debug("controllable set of {} not computed: {}", top.name, e.what());
      return Json::array();
    }
  }

  // Largest t with x0 * t / |x0| feasible for the controller's top problem (x0 direction).
  Json rayFrom(const hierarchy::LevelSpec& top) {
    const util::ProgressStage stage(top.name + ": feasible region along x0 (ray shooting)");
    const VectorXd x0 = s_.simulation.x0;
    const VectorXd d = x0.norm() > 0 ? VectorXd(x0 / x0.norm()) : VectorXd::Unit(x0.size(), 0);
    const auto r = sets::rayShoot(mpcSpec(top, true), VectorXd::Zero(x0.size()), d, 1e7);
    return {{"direction", std::vector<double>(d.data(), d.data() + d.size())}, {"distance", r.feasible ? r.t : 0.0},
            {"feasible_at_origin", r.feasible}, {"x0_distance", x0.norm()},
            // x0 on the boundary counts as inside (the LP's tolerance is ~1e-7 relative)
            {"x0_feasible", r.feasible && r.t >= x0.norm() * (1 - 1e-6)}};
  }

  // paper eq. (EP_stability): r_up (+) E_up inside the N-step controllable set of the controller
  // that takes over when level `up` is dropped (the secondary under the lowest Parent, else the
  // level below as the new top), with that controller's own horizon, sets and terminal set.
  Json epStability(const hierarchy::LevelSpec& up, const hierarchy::LevelSpec& next) {
    Json r = {{"checked_against", next.name}, {"horizon", next.horizon}};
    auto notShown = [&](const std::string& why) {
      r["shown"] = false;
      r["reason"] = why;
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
    int pass = 0;
    Json failing = Json::array();
    for (Index j = 0; j < V.cols(); ++j) {
      const VectorXd v = V.col(j) + up.target;
      if (sets::rayShoot(spec, v, VectorXd::Zero(v.size()), 1.0).feasible)
        ++pass;
      else
        failing.push_back(std::vector<double>(v.data(), v.data() + v.size()));
    }
    r["vertices_checked"] = V.cols();
    r["vertices_steerable"] = pass;
    r["shown"] = pass == V.cols();
    if (pass < V.cols()) {
      r["vertices_not_steerable"] = failing;
      std::ostringstream os;
      os << pass << " of " << V.cols() << " vertices of r (+) E are steerable into the terminal set of " << next.name
         << " in " << next.horizon << " steps";
      r["reason"] = os.str();
    }
    return r;
  }

 private:
  Setup& s_;
  // Tubes designed so far in this file, by everything a design depends on: a Child's tube is
  // the same for the Child, the secondary and a TMPC with the same gain (one design, not three).
  std::map<std::string, tube::Tube> tubes_;
};

// The plugins' registry, the system, the cost, the simulation settings and the output folder
// (phase 1 of both loadSetup and checkHierarchy).
void readSystem(const Json& cfg, const std::string& baseDirectory, Setup& s) {
  validate(cfg, hierarchySchema(), "");
  s.baseDirectory = baseDirectory;
  s.reference = cfg.value("reference", Json::object());
  std::vector<std::string> paths;
  for (const auto& pth : cfg.value("plugin_paths", Json::array())) {
    std::string q = pth.get<std::string>();
    if (!q.empty() && q[0] != '/' && !baseDirectory.empty()) q = baseDirectory + "/" + q;
    paths.push_back(q);
  }
  s.registry = std::make_shared<plugin::Registry>(paths);
  const Json& sys = cfg["system"];
  const std::string plugin = sys["model"].at("plugin").get<std::string>();
  s.system.model = std::make_shared<model::CheckedModel>(
      createPlugin<model::Model>(*s.registry, sys["model"], "plugin", "/system/model"),
      "model plugin '" + plugin + "' (/system/model)");
  const Index n = s.system.model->nx(), m = s.system.model->nu();
  s.system.X = readBox(sys["state_bounds"], "/system/state_bounds", n, true);
  s.system.U = readBox(sys["input_bounds"], "/system/input_bounds", m, true);
  s.system.W = sys.contains("disturbance") ? readBox(sys["disturbance"], "/system/disturbance", n, false)
                                           : Polytope::point(VectorXd::Zero(n));
  s.system.Q = readMatrix(cfg["cost"]["Q"], "/cost/Q", n, n);
  s.system.R = readMatrix(cfg["cost"]["R"], "/cost/R", m, m);
  if (Eigen::LLT<MatrixXd>(s.system.R).info() != Eigen::Success) throw ConfigError("/cost/R", "R must be symmetric positive definite");
  const Json& sim = cfg["simulation"];
  s.simulation.x0 = readVector(sim["x0"], "/simulation/x0", n);
  // names and units for tables and plots (defaults x1.., u1.., no unit)
  auto names = [&](const Json& j, const std::string& pointer, Index size, const std::string& prefix, const std::string& noun) {
    std::vector<std::string> v;
    if (j.is_null()) {
      for (Index i = 0; i < size; ++i) v.push_back(prefix.empty() ? std::string() : prefix + std::to_string(i + 1));
      return v;
    }
    if (static_cast<Index>(j.size()) != size)
      throw ConfigError(pointer, "expected " + std::to_string(size) + " entries (one per " + noun + "), got " + std::to_string(j.size()));
    for (const auto& e : j) v.push_back(e.get<std::string>());
    return v;
  };
  const Json units = sys.value("units", Json::object());
  s.system.stateNames = names(sys.value("state_names", Json()), "/system/state_names", n, "x", "state");
  s.system.inputNames = names(sys.value("input_names", Json()), "/system/input_names", m, "u", "input");
  s.system.stateUnits = names(units.value("states", Json()), "/system/units/states", n, "", "state");
  s.system.inputUnits = names(units.value("inputs", Json()), "/system/units/inputs", m, "", "input");
  s.simulation.steps = readInt(sim["steps"], "/simulation/steps", 1);
  s.simulation.disturbance = sim.value("disturbance", Json{{"kind", "uniform"}, {"seed", 0}});
  if (s.simulation.disturbance.value("kind", "uniform") == "file" && !s.simulation.disturbance.contains("file"))
    throw ConfigError("/simulation/disturbance/file", "required when kind is \"file\"");
  if (!s.system.X.contains(s.simulation.x0)) throw ConfigError("/simulation/x0", "the initial state violates the state bounds");
  s.outputDirectory = cfg.value("output", Json::object()).value("directory", "");
}

}  // namespace

Setup loadSetup(const Json& cfg, const std::string& baseDirectory, const std::vector<std::string>& only) {
  Setup s;
  readSystem(cfg, baseDirectory, s);
  Builder b(s);
  std::vector<ControllerDraft> drafts = b.readControllers(cfg, only);  // checkHierarchy's errors, first
  for (ControllerDraft& d : drafts) s.controllers.push_back(b.buildController(d));
  for (const auto& w : s.warnings) spdlog::warn("{}", w);
  return s;
}

Setup replicate(const Setup& s) {
  Setup r;
  r.registry = s.registry;
  r.system = s.system;
  r.simulation = s.simulation;
  r.outputDirectory = s.outputDirectory;
  r.warnings = s.warnings;
  r.baseDirectory = s.baseDirectory;
  r.reference = s.reference;
  for (const auto& c : s.controllers)
    r.controllers.push_back({c.name, std::make_unique<hierarchy::StackController>(c.controller->replica()), c.sets});
  return r;
}

CheckResult checkHierarchy(const Json& cfg, const std::string& baseDirectory, const std::vector<std::string>& only) {
  Setup s;
  readSystem(cfg, baseDirectory, s);
  Builder b(s);
  CheckResult r;
  r.nx = s.system.model->nx();
  r.nu = s.system.model->nu();
  for (const ControllerDraft& d : b.readControllers(cfg, only)) r.controllers.push_back(d.name);
  return r;
}

std::vector<std::string> checkInitialState(const Setup& s) {
  std::vector<std::string> outside;
  bool anyInsideOrUnknown = false;
  std::ostringstream x0;
  x0 << "[" << s.simulation.x0.transpose().format(Eigen::IOFormat(6, Eigen::DontAlignCols, ", ", ", ")) << "]";
  for (const auto& c : s.controllers) {
    if (!c.sets.contains("ray_distance")) {
      anyInsideOrUnknown = true;
      continue;
    }
    const Json& r = c.sets["ray_distance"];
    if (r["x0_feasible"].get<bool>()) {
      anyInsideOrUnknown = true;
      continue;
    }
    const double d = r["distance"].get<double>(), d0 = r["x0_distance"].get<double>();
    std::ostringstream os;
    os.precision(6);
    if (!r["feasible_at_origin"].get<bool>())
      os << c.name << ": its problem is infeasible even at the origin";
    else
      os << c.name << ": feasible up to " << d << " along x0's direction, x0 is at " << d0 << " (" << d0 - d << " outside, "
         << d0 / d << " times the feasible distance)";
    outside.push_back(os.str());
  }
  if (!anyInsideOrUnknown) {
    std::string msg = "/simulation/x0: x0 = " + x0.str() + " lies outside the feasible region of every controller (ray shooting from the origin):";
    for (const auto& o : outside) msg += "\n  " + o;
    msg += "\nmove x0 closer to the target, lengthen a horizon, or add a Parent level";
    throw Error(msg);
  }
  std::vector<std::string> warnings;
  for (const auto& o : outside) warnings.push_back("x0 = " + x0.str() + " is outside the feasible region of " + o);
  return warnings;
}

}  // namespace pcmpc::config
