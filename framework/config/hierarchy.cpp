#include "config/hierarchy.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <map>
#include <limits>
#include <random>
#include <tuple>
#include <sstream>

#include "design/designer.hpp"
#include "io/report_json.hpp"
#include "model/checked_model.hpp"
#include "tube/tube_designer.hpp"
#include "util/error.hpp"

namespace pcmpc::config {

using namespace json;  // typed reads and schema validation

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
        "x0_region": {"type": "object", "additionalProperties": false, "required": ["lower", "upper"],
                      "properties": {"lower": {"type": "array"}, "upper": {"type": "array"}}},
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
    "on_infeasible": {"enum": ["inflate", "warm-start"]},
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

// A level's schema without some of its keys: one put where it does not belong is an error, not ignored.
Json levelSchemaWithout(std::initializer_list<const char*> keys) {
  Json j = levelSchema();
  for (const char* k : keys) j["properties"].erase(k);
  return j;
}
// A level of a stack: without the controller's keys.
const Json& stackLevelSchema() {
  static const Json s = levelSchemaWithout({"type", "levels", "secondary", "resolve_trigger"});
  return s;
}
// A tmpc controller: one level, with the controller's type and description and without a stack's
// keys (levels, secondary, resolve_trigger) or a stack level's (role, update_every).
const Json& tmpcSchema() {
  static const Json s = levelSchemaWithout({"levels", "secondary", "resolve_trigger", "role", "update_every"});
  return s;
}
// A stack controller: only its own keys (a level's, e.g. horizon, belong to its levels).
const Json& stackSchema() {
  static const Json s = [] {
    Json j = Json::object();
    j["type"] = "object";
    j["additionalProperties"] = false;
    j["properties"] = Json::object();
    for (const char* k : {"type", "description", "levels", "secondary", "resolve_trigger"}) j["properties"][k] = levelSchema()["properties"][k];
    return j;
  }();
  return s;
}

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

// The plugin named by j[key] ("plugin", "designer") with its options j["options"], where j is at
// pointer p; a plugin that is not found is an error at the name's pointer. With `notLoaded`, a
// plugin the registry does not load (Registry::loadOnlyInstalled) is a note there and null.
template <class Interface>
std::shared_ptr<Interface> createPlugin(const plugin::Registry& registry, const Json& j, const std::string& key, const std::string& p,
                                        std::vector<std::string>* notLoaded = nullptr) {
  try {
    return registry.create<Interface>(j.at(key).get<std::string>(), j.value("options", Json::object()), ptr(p, "options"));
  } catch (const plugin::PluginNotFound& e) {
    throw ConfigError(ptr(p, key), e.what());
  } catch (const plugin::PluginNotLoaded& e) {
    if (!notLoaded) throw;
    notLoaded->push_back(ptr(p, key) + ": " + e.what() + "; its options (" + ptr(p, "options") + ") were not checked");
    return nullptr;
  }
}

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

class Builder {
 public:
  /// `notes`: checkHierarchy's, where plugins that are not loaded are noted (createPlugin).
  explicit Builder(Setup& s, std::vector<std::string>* notes = nullptr) : s_(s), notes_(notes) {}

  // Phase 1 of a gain: a matrix K (shape; A + B K must be Schur), or what an LQR design needs
  // ("lqr": the cost's Q and R; {"lqr": {"Q", "R"}}: shapes, R positive definite).
  design::Gain readGain(const Json& j, const std::string& p, const MatrixXd& A, const MatrixXd& B, const std::string& what) {
    design::Gain g;
    g.pointer = p;
    g.what = what;
    if (j.is_string()) {
      if (j.get<std::string>() != "lqr") throw ConfigError(p, "expected \"lqr\" or an object {\"K\": ...} / {\"lqr\": {...}}");
      g.Q = s_.system.Q;
      g.R = s_.system.R;
    } else if (j.contains("K")) {
      g.K = readMatrix(j["K"], ptr(p, "K"), B.cols(), A.rows());
      design::checkStabilising(*g.K, A, B, what, ptr(p, "K"));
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

  // Phase 1 of a level: every read and check that needs no design (the model, sizes, horizons,
  // the target, gains, the plugins' options). Errors name their pointer; nothing is designed or
  // solved (LQR gains, tubes and sets are phase 2).
  design::LevelChoice readLevel(const Json& j, const std::string& p, const std::string& name, bool isChild, bool needTerminal) {
    validate(j, levelSchema(), p);
    design::LevelChoice d;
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
    s.vss = design::steadyInput(*s.model, s.target, ptr(p, "target"));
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
      const Json& o = tj["model_error"];
      design::ModelErrorOptions mo;
      mo.samples = o.value("samples", mo.samples);
      mo.seed = o.value("seed", mo.seed);
      mo.margin = o.value("margin", mo.margin);
      mo.maxIterations = o.value("max_iterations", mo.maxIterations);
      d.modelError = mo;
    }
    d.designer = createPlugin<tube::TubeDesigner>(*s_.registry, tj, "designer", ptr(p, "tube"), notes_);
    if (j.contains("state_set"))
      d.stateSet = readHalfWidths(j["state_set"].at("half_widths"), ptr(ptr(p, "state_set"), "half_widths"), n);
    if (j.contains("input_set"))
      d.inputSet = readHalfWidths(j["input_set"].at("half_widths"), ptr(ptr(p, "input_set"), "half_widths"), m);
    // terminal set and cost
    const Json term = j.value("terminal", Json::object());
    const std::string tp = ptr(p, "terminal");
    const std::string terminalKind = term.value("set", needTerminal ? "max-invariant" : "none");
    d.terminal = terminalKind == "max-invariant" ? design::TerminalKind::MaxInvariant
                 : terminalKind == "box"         ? design::TerminalKind::Box
                 : terminalKind == "point"       ? design::TerminalKind::Point
                                                 : design::TerminalKind::None;
    d.terminalSymmetric = term.value("symmetric", false);
    d.terminalMaxIterations = term.value("max_iterations", 500);
    if (term.contains("gain")) d.terminalGain = readGain(term["gain"], ptr(tp, "gain"), d.A, d.B, "the terminal gain");
    if (d.terminal == design::TerminalKind::Box) {
      if (!term.contains("half_widths")) throw ConfigError(ptr(tp, "half_widths"), "required for a box terminal set");
      d.terminalHalfWidths = readHalfWidths(term["half_widths"], ptr(tp, "half_widths"), n);
    }
    if (needTerminal && d.terminal == design::TerminalKind::None) throw ConfigError(ptr(tp, "set"), "this level is a top level and needs a terminal set");
    if (term.contains("cost")) d.terminalCost = readMatrix(term["cost"], ptr(tp, "cost"), n, n);
    // solver: created (its options checked)
    s.rowScreening = j.value("row_screening", true);
    s.deadlineMs = j.value("deadline_ms", 0.0);
    s.inflateOnInfeasible = j.value("on_infeasible", std::string("inflate")) == "inflate";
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
      s.qpLarge = createPlugin<solver::QpSolver>(*s_.registry, large, "plugin", sp, notes_);
      const auto registry = s_.registry;
      const std::string op = ptr(sp, "options");
      s.makeQpLarge = [registry, op] { return registry->create<solver::QpSolver>("sparse-ipm", Json::object(), op); };
      sj = Json{{"plugin", "dense-active-set"}};
    }
    if (s.linear)
      s.qp = createPlugin<solver::QpSolver>(*s_.registry, sj, "plugin", sp, notes_);
    else
      s.nlp = createPlugin<solver::NlpSolver>(*s_.registry, sj, "plugin", sp, notes_);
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
    d.designerKey = tj.dump();
    d.modelKey = j.value("model", Json()).dump();
    return d;
  }

  // Phase 1 of a controller: its levels (Child first), the secondary and the stack's start-up rules.
  design::ControllerChoice readController(const std::string& name, const Json& c, const std::string& p) {
    design::ControllerChoice d;
    d.name = name;
    d.pointer = p;
    // validated against its own kind's keys only (a tmpc unless "type" is "stack")
    d.type = c.is_object() && c.contains("type") && c["type"] == "stack" ? design::ControllerType::Stack : design::ControllerType::Tmpc;
    if (d.type == design::ControllerType::Tmpc) {
      if (c.contains("levels")) throw ConfigError(ptr(p, "levels"), "a tmpc controller has no levels (use \"type\": \"stack\")");
      if (c.contains("secondary")) throw ConfigError(ptr(p, "secondary"), "a tmpc controller has no secondary (use \"type\": \"stack\")");
      if (c.contains("resolve_trigger"))
        throw ConfigError(ptr(p, "resolve_trigger"), "a tmpc controller has no Parent to re-solve: resolve_trigger belongs to a stack");
      if (c.contains("update_every"))
        throw ConfigError(ptr(p, "update_every"), "a tmpc controller solves at every step: update_every belongs to a stack's Parent level");
      if (c.contains("role")) throw ConfigError(ptr(p, "role"), "a tmpc controller is one level: role belongs to the levels of a stack");
      validate(c, tmpcSchema(), p);  // (the known keys it lists are a tmpc's)
      d.levels.push_back(readLevel(c, p, name, true, true));
      design::checkStack(d);
      return d;
    }
    validate(c, stackSchema(), p);  // (a level's key on the stack itself is an unknown key)
    if (!c.contains("levels")) throw ConfigError(ptr(p, "levels"), "required key is missing");
    const Json& L = c["levels"];
    const std::string lp = ptr(p, "levels");
    const size_t nl = L.size();
    for (size_t i = 0; i < nl; ++i) {
      validate(L[i], stackLevelSchema(), ptr(lp, i));  // "role" must be a string before it is compared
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
      if (it.key() != "horizon" && it.key() != "terminal" && it.key() != "solver" && it.key() != "input_set" && it.key() != "deadline_ms" &&
          it.key() != "on_infeasible")
        throw ConfigError(ptr(secp, it.key()), "unknown key (known keys: horizon, terminal, solver, input_set, deadline_ms, on_infeasible)");
      validate(it.value(), props[it.key()], ptr(secp, it.key()));  // before "terminal" is looked into
      secLevel[it.key()] = it.value();
    }
    if (!secLevel.contains("terminal") || !secLevel["terminal"].contains("set"))
      secLevel["terminal"]["set"] = "max-invariant";
    d.secondary = readLevel(secLevel, secp, name + "/secondary", true, true);
    const std::string trigger = c.value("resolve_trigger", std::string("tube-exit"));
    d.triggerPointer = ptr(p, "resolve_trigger");
    d.trigger = trigger == "paper" ? design::Trigger::Paper : design::Trigger::TubeExit;
    design::checkStack(d);  // the start-up rules between consecutive levels
    if (trigger != "tube-exit" && trigger != "paper")
      throw ConfigError(d.triggerPointer, "unknown trigger '" + trigger + "' (\"tube-exit\" or \"paper\")");
    return d;
  }

  // Phase 1 of every controller (or of those named in `only`): every error of the file that needs
  // no design comes before the first gain, tube or set is computed.
  std::vector<design::ControllerChoice> readControllers(const Json& cfg, const std::vector<std::string>& only) {
    std::vector<design::ControllerChoice> drafts;
    for (const auto& name : only)
      if (!cfg["controllers"].contains(name)) {
        std::string have;
        for (auto it = cfg["controllers"].begin(); it != cfg["controllers"].end(); ++it) have += (have.empty() ? "" : ", ") + it.key();
        throw ConfigError("/controllers", "no controller named '" + name + "'; this file has: " + (have.empty() ? "none" : have));
      }
    for (auto it = cfg["controllers"].begin(); it != cfg["controllers"].end(); ++it) {
      if (!only.empty() && std::find(only.begin(), only.end(), it.key()) == only.end()) continue;
      try {
        drafts.push_back(readController(it.key(), it.value(), ptr("/controllers", it.key())));
      } catch (const plugin::PluginNotLoaded& e) {  // a level's own model (checkHierarchy only: notes_)
        if (!notes_) throw;
        notes_->push_back(ptr("/controllers", it.key()) + ": not checked beyond this point: " + e.what());
        design::ControllerChoice named;
        named.name = it.key();
        drafts.push_back(std::move(named));
      }
    }
    if (drafts.empty()) throw ConfigError("/controllers", "no controller to run");
    return drafts;
  }

 private:
  Setup& s_;
  std::vector<std::string>* notes_;
};

// The names in "reference" are this file's controllers (ms_per_iteration) and levels (ms_per_solve,
// named as in the summaries): a misspelt one would be compared with nothing, so it is a warning
// (an error under `validate --strict`; a file derived from an example may drop a named controller).
void checkReferenceNames(const Json& cfg, std::vector<std::string>& warnings) {
  if (!cfg.contains("reference") || !cfg.contains("controllers") || !cfg["controllers"].is_object()) return;
  std::vector<std::string> controllers, levels;
  for (auto it = cfg["controllers"].begin(); it != cfg["controllers"].end(); ++it) {
    controllers.push_back(it.key());
    const Json& c = it.value();
    const bool stack = c.is_object() && c.contains("type") && c["type"].is_string() && c["type"].get<std::string>() == "stack";
    if (stack && c.contains("levels") && c["levels"].is_array()) {  // (a "type" of the wrong kind: reported by the schema)
      levels.push_back(it.key() + "/child");
      for (size_t l = 1; l < c["levels"].size(); ++l) levels.push_back(it.key() + "/parent " + std::to_string(l));
      levels.push_back(it.key() + "/secondary");
    } else {
      levels.push_back(it.key());
    }
  }
  auto check = [&](const char* key, const std::vector<std::string>& names, const char* what) {
    const Json& r = cfg["reference"];
    if (!r.is_object() || !r.contains(key) || !r[key].is_object()) return;  // (wrong kinds: reported by the schema)
    for (auto it = r[key].begin(); it != r[key].end(); ++it)
      if (std::find(names.begin(), names.end(), it.key()) == names.end()) {
        std::string have;
        for (const auto& n : names) have += (have.empty() ? "" : ", ") + n;
        warnings.push_back(ptr(ptr("/reference", key), it.key()) + ": no " + what + " named '" + it.key() +
                           "' (compared with nothing); this file has: " + have);
      }
  };
  check("ms_per_iteration", controllers, "controller");
  check("ms_per_solve", levels, "level");
}

// The plugins' registry: the file's plugin_paths (relative to its folder) are searched first when
// the user allows them; otherwise they are ignored with a warning and no folder of them is looked
// into but to say, for a plugin not found, which of them holds its file. The registry's own
// warnings (a plugin that shadows an installed one) are collected, not logged (takeRegistryWarnings).
void makeRegistry(const Json& cfg, const std::string& baseDirectory, const LoadOptions& options, Setup& s) {
  std::vector<std::string> paths;
  const Json list = cfg.value("plugin_paths", Json::array());
  for (size_t i = 0; i < list.size(); ++i) {
    std::string q = list[i].get<std::string>();
    if (q.empty()) throw ConfigError(ptr("/plugin_paths", i), "an empty folder name (give a folder, relative to this file or absolute)");
    if (q[0] != '/' && !baseDirectory.empty()) q = baseDirectory + "/" + q;
    paths.push_back(q);
  }
  const bool allowed = filePluginPathsAllowed(options);
  s.registry = std::make_shared<plugin::Registry>(allowed ? paths : std::vector<std::string>{});
  s.registry->logWarnings(false);
  s.registry->loadOnlyInstalled(options.loadOnlyInstalled);
  if (!allowed && !paths.empty()) {
    std::string folders;
    for (size_t i = 0; i < paths.size(); ++i) folders += (i ? ", " : "") + ptr("/plugin_paths", i) + " " + paths[i];
    s.warnings.push_back("/plugin_paths: ignored, no plugin is loaded from " + folders +
                         " (a hierarchy file's plugin_paths are searched only when you allow them: --allow-file-plugin-paths, "
                         "PCMPC_ALLOW_FILE_PLUGIN_PATHS=1, or pcmpc.load(..., allow_file_plugin_paths=True))");
    s.registry->setIgnoredPaths(paths);
  }
}

// The registry's warnings not yet in s.warnings, appended.
void takeRegistryWarnings(Setup& s) {
  for (const auto& w : s.registry->warnings())
    if (std::find(s.warnings.begin(), s.warnings.end(), w) == s.warnings.end()) s.warnings.push_back(w);
}

// The plugins' registry, the system, the cost, the simulation settings and the output folder
// (phase 1 of both loadSetup and checkHierarchy).
void readSystem(const Json& cfg, const std::string& baseDirectory, const LoadOptions& options, Setup& s) {
  validate(cfg, hierarchySchema(), "");
  s.baseDirectory = baseDirectory;
  s.reference = cfg.value("reference", Json::object());
  checkReferenceNames(cfg, s.warnings);
  makeRegistry(cfg, baseDirectory, options, s);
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
  {  // Q: symmetric positive semidefinite (the stage cost and every LQR design need it)
    const MatrixXd& Q = s.system.Q;
    const double scale = 1.0 + Q.cwiseAbs().maxCoeff();
    if ((Q - Q.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale) throw ConfigError("/cost/Q", "Q must be symmetric");
    const double lmin = Eigen::SelfAdjointEigenSolver<MatrixXd>(Q, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
    if (lmin < -1e-12 * scale)
      throw ConfigError("/cost/Q", "Q must be positive semidefinite (its smallest eigenvalue is " + std::to_string(lmin) + ")");
  }
  const Json& sim = cfg["simulation"];
  s.simulation.x0 = readVector(sim["x0"], "/simulation/x0", n);
  if (sim.contains("x0_region")) {  // Monte Carlo start states: a box inside X (checked below)
    const Polytope box = readBox(sim["x0_region"], "/simulation/x0_region", n, false);
    s.simulation.x0Region = box.boundingBox();
  }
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
  {  // /simulation/disturbance (its kinds and the seed's range are checked by the schema)
    const Json d = sim.value("disturbance", Json::object());
    const std::string kind = d.value("kind", "uniform");
    using Kind = pcmpc::sim::DisturbanceSpec::Kind;
    auto& spec = s.simulation.disturbance;
    spec.kind = kind == "vertices" ? Kind::Vertices : kind == "zero" ? Kind::Zero : kind == "file" ? Kind::File : Kind::Uniform;
    spec.seed = d.value("seed", std::uint64_t{0});
    if (spec.kind == Kind::File && !d.contains("file"))
      throw ConfigError("/simulation/disturbance/file", "required when kind is \"file\"");
    spec.file = d.value("file", "");
  }
  if (!s.system.X.contains(s.simulation.x0)) {
    const auto [lo, hi] = s.system.X.boundingBox();
    auto num = [](double v) {
      char b[32];
      std::snprintf(b, sizeof b, "%g", v);
      return std::string(b);
    };
    std::string where;
    for (Index i = 0; i < s.simulation.x0.size() && where.empty(); ++i)
      if (s.simulation.x0(i) < lo(i) || s.simulation.x0(i) > hi(i))
        where = ": entry " + std::to_string(i) + " (" + s.system.stateNames[static_cast<size_t>(i)] + ") is " + num(s.simulation.x0(i)) +
                ", outside [" + num(lo(i)) + ", " + num(hi(i)) + "]";
    throw ConfigError("/simulation/x0", "the initial state violates the state bounds" + where);
  }
  if (s.simulation.x0Region) {
    const auto [lo, hi] = s.system.X.boundingBox();
    const auto& [rl, ru] = *s.simulation.x0Region;
    for (Index i = 0; i < rl.size(); ++i)
      if (rl(i) < lo(i) || ru(i) > hi(i))
        throw ConfigError(ptr(rl(i) < lo(i) ? "/simulation/x0_region/lower" : "/simulation/x0_region/upper", static_cast<size_t>(i)),
                          "the start region leaves the state bounds in entry " + std::to_string(i) + " (" +
                              s.system.stateNames[static_cast<size_t>(i)] + ")");
  }
  s.outputDirectory = cfg.value("output", Json::object()).value("directory", "");
}

}  // namespace

bool filePluginPathsAllowed(const LoadOptions& options) {
  const char* env = std::getenv("PCMPC_ALLOW_FILE_PLUGIN_PATHS");
  return options.allowFilePluginPaths || (env && std::string(env) == "1");
}

Setup loadSetup(const Json& cfg, const std::string& baseDirectory, const std::vector<std::string>& only, const LoadOptions& options) {
  Setup s;
  LoadOptions o = options;
  o.loadOnlyInstalled = false;  // (checkHierarchy's)
  readSystem(cfg, baseDirectory, o, s);
  Builder b(s);
  std::vector<design::ControllerChoice> choices = b.readControllers(cfg, only);  // checkHierarchy's errors, first
  design::Designer designer(s.system, s.simulation.x0);
  for (design::ControllerChoice& c : choices) {
    design::ControllerDesign d = designer.design(c);
    s.controllers.push_back({d.name, std::move(d.controller), std::move(d.report)});
  }
  takeRegistryWarnings(s);
  s.warnings.insert(s.warnings.end(), designer.warnings().begin(), designer.warnings().end());
  for (const auto& w : s.warnings) spdlog::warn("{}", w);
  s.registry->logWarnings(true);  // (plugins created later: the replicas' solvers)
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
    r.controllers.push_back({c.name, std::make_unique<hierarchy::StackController>(c.controller->replica()), c.report});
  return r;
}

CheckResult checkHierarchy(const Json& cfg, const std::string& baseDirectory, const std::vector<std::string>& only,
                           const LoadOptions& options) {
  Setup s;
  CheckResult r;
  try {
    readSystem(cfg, baseDirectory, options, s);
  } catch (const plugin::PluginNotLoaded& e) {  // the system model (loadOnlyInstalled): only the schema is checked
    r.notes.push_back("/system/model/plugin: " + std::string(e.what()) +
                      "; nothing that needs the model was checked (sizes, bounds, gains, targets, the controllers beyond their names)");
    std::string have;
    for (auto it = cfg["controllers"].begin(); it != cfg["controllers"].end(); ++it) {
      have += (have.empty() ? "" : ", ") + it.key();
      if (only.empty() || std::find(only.begin(), only.end(), it.key()) != only.end()) r.controllers.push_back(it.key());
    }
    for (const auto& name : only)  // (readControllers' message)
      if (!cfg["controllers"].contains(name)) throw ConfigError("/controllers", "no controller named '" + name + "'; this file has: " + have);
    takeRegistryWarnings(s);
    r.warnings = s.warnings;
    return r;
  }
  Builder b(s, &r.notes);
  r.nx = s.system.model->nx();
  r.nu = s.system.model->nu();
  {
    const auto st = s.system.model->structure();
    r.linear = st && st->linear;
    std::tie(r.A, r.B) = design::predictionModel(*s.system.model, Eigen::VectorXd::Zero(r.nx), Eigen::VectorXd::Zero(r.nu));
  }
  for (const design::ControllerChoice& d : b.readControllers(cfg, only)) r.controllers.push_back(d.name);
  takeRegistryWarnings(s);
  r.warnings = s.warnings;
  return r;
}

namespace {
Json withoutSolvers(Json j) {
  if (j.is_object()) {
    j.erase("solver");
    for (auto& [key, value] : j.items()) value = withoutSolvers(value);
  } else if (j.is_array()) {
    for (auto& value : j) value = withoutSolvers(value);
  }
  return j;
}
}  // namespace

std::vector<std::pair<std::string, std::string>> solverVariants(const Json& cfg) {
  std::vector<std::pair<std::string, std::string>> pairs;
  const Json cs = cfg.value("controllers", Json::object());
  for (auto a = cs.begin(); a != cs.end(); ++a)
    for (auto b = std::next(a); b != cs.end(); ++b)
      if (a.value() != b.value() && withoutSolvers(a.value()) == withoutSolvers(b.value())) pairs.emplace_back(a.key(), b.key());
  return pairs;
}

std::vector<std::string> checkInitialState(const Setup& s) {
  std::vector<const design::ControllerReport*> reports;
  for (const auto& c : s.controllers) reports.push_back(&c.report);
  return design::checkInitialState(reports, s.simulation.x0);
}

Json setsReport(const Setup& s) {
  Json j = {{"controllers", Json::object()}, {"warnings", s.warnings}};
  for (const auto& c : s.controllers) j["controllers"][c.name] = io::toJson(c.report);
  j["x0"] = std::vector<double>(s.simulation.x0.data(), s.simulation.x0.data() + s.simulation.x0.size());
  auto box = [](const sets::Polytope& P) {
    const auto bb = P.boundingBox();  // infinite bounds are written as null
    return Json{{"lower", std::vector<double>(bb.first.data(), bb.first.data() + bb.first.size())},
                {"upper", std::vector<double>(bb.second.data(), bb.second.data() + bb.second.size())}};
  };
  j["system"] = {{"state_names", s.system.stateNames}, {"input_names", s.system.inputNames},
                 {"state_units", s.system.stateUnits}, {"input_units", s.system.inputUnits},
                 {"state_bounds", box(s.system.X)}, {"input_bounds", box(s.system.U)}};
  return j;
}

}  // namespace pcmpc::config
