// Automatic design of a hierarchy (autodesign/autodesign.hpp; the method: docs/design.md).
#include "autodesign/autodesign.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <optional>
#include <sstream>

#include "config/hierarchy.hpp"
#include "control/lqr.hpp"
#include "design/designer.hpp"
#include "sets/controllable.hpp"
#include "sim/closed_loop.hpp"
#include "sim/disturbance.hpp"
#include "util/error.hpp"

namespace pcmpc::autodesign {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using json::Json;

constexpr double kFeasible = 0.0;  // a ray margin t - 1 at least this counts as reaching the point (no point outside)
// A nonlinear top level's feasible region is no polytope: besides the region's points, its first
// problem is solved from this many uniform points of the region's box (seeded), and the region is
// reported as sampled, not certified.
constexpr int kInteriorSamples = 1000;
constexpr int kMaxTmpcHorizon = 400;
constexpr int kMaxSecondaryHorizon = 60;
// A Parent tube takes at most this share of the state room around its target left by the levels
// below: the top level plans in what all tubes leave (with 3 Parents still about half).
constexpr double kTubeRoomShare = 0.2;
constexpr int kBlockings[] = {1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64};

Json vec(const VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

Json mat(const MatrixXd& M) {
  Json rows = Json::array();
  for (Index i = 0; i < M.rows(); ++i) rows.push_back(vec(M.row(i).transpose()));
  return rows;
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

std::string str(const VectorXd& v) {
  std::string s = "[";
  for (Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + num(v(i));
  return s + "]";
}

std::string str(const MatrixXd& M) {
  std::string s = "[";
  for (Index i = 0; i < M.rows(); ++i) s += (i ? "; " : "") + str(VectorXd(M.row(i).transpose())).substr(1, std::string::npos);
  for (auto& c : s)
    if (c == ']') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s + "]";
}

// The loader's warnings are the search's business while it tries candidates (restored on exit).
struct QuietLog {
  spdlog::level::level_enum old = spdlog::get_level();
  QuietLog() {
    if (old > spdlog::level::debug) spdlog::set_level(spdlog::level::err);
  }
  ~QuietLog() { spdlog::set_level(old); }
  QuietLog(const QuietLog&) = delete;
  QuietLog& operator=(const QuietLog&) = delete;
};

// A candidate's error for the notes: a ConfigError's pointer within the candidate controller.
std::string reasonOf(const Error& e) {
  if (const auto* c = dynamic_cast<const ConfigError*>(&e)) {
    std::string where = c->pointer();
    const std::string prefix = "/controllers/candidate";
    if (where.rfind(prefix, 0) == 0) where = where.substr(prefix.size());
    return (where.empty() ? std::string() : where + ": ") + c->message();
  }
  return e.what();
}

// Smallest ray margin over the points: for each p, t - 1 with t the largest step along p - from
// that keeps the problem feasible (one LP each). >= 0: every point is feasible.
struct Reach {
  double margin = std::numeric_limits<double>::infinity();
  Index worst = -1;
  bool fromFeasible = true;
};

Reach reach(const sets::LinearMpcSpec& spec, const VectorXd& from, const std::vector<VectorXd>& pts) {
  Reach r;
  for (size_t i = 0; i < pts.size(); ++i) {
    const VectorXd d = pts[i] - from;
    if (d.norm() <= 1e-12 * (1 + from.norm())) continue;
    const sets::RayResult ray = sets::rayShoot(spec, from, d, 1e3);
    if (!ray.feasible) {
      r.fromFeasible = false;
      r.margin = -1.0;
      r.worst = static_cast<Index>(i);
      return r;
    }
    if (ray.t - 1.0 < r.margin) {
      r.margin = ray.t - 1.0;
      r.worst = static_cast<Index>(i);
    }
  }
  return r;
}

// One Parent as chosen.
struct ParentChoice {
  double rho = 1.0;   // its LQR weight R * rho
  double beta = 0.3;  // share of the level below's input half widths its tube may use
  VectorXd target;
  int horizon = 0, blocking = 1, updateEvery = 1;
  Json tube;
  double margin = -1.0;  // reach margin over the start points as the top
  std::vector<Choice> why;
};

struct Designing {
  const Request& req;
  Index n = 0, nu = 0;
  bool linear = true;
  MatrixXd Q, R;
  MatrixXd A, B;          // the prediction model at the origin
  double childRho = 1.0;  // the Child's LQR weight R * childRho
  bool compensate = false;  // nonlinear Childs: the matched-nonlinearity compensation in the ancillary law
  std::vector<std::string> notes;

  explicit Designing(const Request& r) : req(r) {}

  Json file(const Json& controllers, const VectorXd& x0, int steps) const {
    Json cfg = Json::object();
    if (req.system.contains("description")) cfg["description"] = req.system["description"];
    cfg["system"] = req.system.at("system");
    cfg["cost"] = req.system.at("cost");
    cfg["controllers"] = controllers;
    cfg["simulation"] = {{"x0", vec(x0)}, {"steps", steps}, {"disturbance", {{"kind", "uniform"}, {"seed", 1}}}};
    return cfg;
  }

  config::Setup load(const Json& controllers, const VectorXd& x0) const {
    const QuietLog quiet;
    return config::loadSetup(file(controllers, x0, 1), req.baseDirectory);
  }

  Json gain(double rho) const { return {{"lqr", {{"Q", mat(Q)}, {"R", mat(R * rho)}}}}; }

  Json childTube() const {
    Json t = n == 2 ? Json{{"designer", "mrpi-outer"}, {"options", {{"epsilon", 0.01}}}} : Json{{"designer", "rpi-directions"}};
    if (!linear && !compensate) t["model_error"] = Json::object();
    return t;
  }

  Json childSolver() const {
    return linear ? Json{{"plugin", "dense-active-set"}} : Json{{"plugin", "sqp"}, {"options", {{"max_iterations", 20}}}};
  }

  Json childGain() const {
    Json g = gain(childRho);
    if (compensate) g["compensate"] = true;
    return g;
  }

  Json tmpc(int N) const {
    return {{"type", "tmpc"}, {"horizon", N}, {"ancillary", childGain()}, {"tube", childTube()},
            {"terminal", {{"set", "max-invariant"}, {"gain", "lqr"}}}, {"solver", linear ? Json{{"plugin", "dense-active-set"}} : childSolver()}};
  }

  Json stack(const std::vector<ParentChoice>& parents, int childN, int secondaryN) const {
    Json levels = Json::array();
    for (auto it = parents.rbegin(); it != parents.rend(); ++it) {
      const ParentChoice& p = *it;
      levels.push_back({{"role", "parent"}, {"horizon", p.horizon}, {"blocking", p.blocking}, {"update_every", p.updateEvery},
                        {"target", vec(p.target)}, {"ancillary", gain(p.rho)}, {"tube", p.tube},
                        {"terminal", {{"set", "max-invariant"}, {"gain", gain(p.rho)}}}, {"solver", {{"plugin", "dense-active-set"}}}});
    }
    levels.push_back({{"role", "child"}, {"horizon", childN}, {"ancillary", childGain()}, {"tube", childTube()}, {"solver", childSolver()}});
    return {{"type", "stack"}, {"levels", levels},
            {"secondary", {{"horizon", secondaryN}, {"terminal", {{"set", "max-invariant"}, {"gain", "lqr"}}}}}};
  }
};

// Half widths of a box around `r` inside the bounding box of P, scaled by `share`.
VectorXd roomAround(const sets::Polytope& P, const VectorXd& r, double share) {
  const auto [lo, hi] = P.boundingBox();
  VectorXd h(r.size());
  for (Index i = 0; i < r.size(); ++i) {
    double room = std::min(hi(i) - r(i), r(i) - lo(i));
    if (!std::isfinite(room) || room > 1e6) room = 1e6;
    h(i) = share * std::max(room, 0.0);
  }
  return h;
}


// The smallest d in [lo, hi] with ok(d), given ok(hi) (ok monotone in d up to LP noise).
template <class F>
int smallest(int lo, int hi, F&& ok) {
  while (lo < hi) {
    const int mid = lo + (hi - lo) / 2;
    if (ok(mid))
      hi = mid;
    else
      lo = mid + 1;
  }
  return hi;
}

// The nearest update period to `want` that nests on the level below's (a multiple of `below`) and
// keeps M < N_parent - N_child (paper: the Parent's plan must still cover the Child's horizon).
int updatePeriod(int want, int below, int gap) {
  int m = std::max(below, (want / below) * below);
  while (m >= gap && m > below) m -= below;
  return m < gap ? m : 0;  // 0: no period fits
}

Timing timeController(const config::Setup& s, hierarchy::StackController& c, const std::vector<VectorXd>& starts, int steps) {
  Timing t;
  t.controller = c.name();
  std::vector<double> all;
  {  // a warm-up run (first solves, caches), not counted
    const MatrixXd w = MatrixXd::Zero(s.system.X.dim(), std::min(steps, 20));
    c.reset();
    (void)sim::runClosedLoop(c, s.system, starts.front(), w);
  }
  for (size_t i = 0; i < starts.size(); ++i) {
    sim::DisturbanceSpec d;
    d.kind = sim::DisturbanceSpec::Kind::Uniform;
    d.seed = 1 + i;
    const MatrixXd w = sim::makeDisturbance(d, s.system.W, steps, s.baseDirectory);
    c.reset();
    const sim::RunResult r = sim::runClosedLoop(c, s.system, starts[i], w);
    if (!r.summary.error.empty()) throw Error("design: the timing run of " + c.name() + " from " + str(starts[i]) + " failed: " + r.summary.error);
    for (const auto& rec : r.steps) all.push_back(rec.totalMs);
    ++t.runs;
  }
  const sim::TimeStats st = sim::timeStats(all);
  t.medianMs = st.median;
  t.p99Ms = st.p99;
  t.maxMs = st.max;
  t.meanMs = st.mean;
  t.steps = static_cast<int>(st.count);
  return t;
}

}  // namespace

StartRegion readStartRegion(const std::string& text, Index n) {
  StartRegion r;
  std::string t = text;
  t.erase(0, t.find_first_not_of(" \t\n"));
  const bool box = !t.empty() && t[0] == '{';
  auto fail = [&](const std::string& why) -> void { throw RegionError("--start: " + why, box); };
  if (box) {
    Json j;
    try {
      j = Json::parse(t);
    } catch (const std::exception& e) {
      fail(std::string("not valid JSON: ") + e.what());
    }
    for (const auto& item : j.items())
      if (item.key() != "lower" && item.key() != "upper") fail("unknown key \"" + item.key() + "\" (a box has \"lower\" and \"upper\")");
    for (const char* k : {"lower", "upper"}) {
      if (!j.contains(k) || !j[k].is_array()) fail(std::string("expected {\"lower\": [...], \"upper\": [...]}, the key \"") + k + "\" is missing");
      if (static_cast<Index>(j[k].size()) != n)
        fail(std::string("/") + k + ": expected " + std::to_string(n) + " entries (one per state), got " + std::to_string(j[k].size()));
      for (size_t i = 0; i < j[k].size(); ++i)
        if (!j[k][i].is_number() || !std::isfinite(j[k][i].get<double>())) fail(std::string("/") + k + "/" + std::to_string(i) + ": expected a finite number");
    }
    r.lower = VectorXd(n);
    r.upper = VectorXd(n);
    for (Index i = 0; i < n; ++i) {
      r.lower(i) = j["lower"][static_cast<size_t>(i)].get<double>();
      r.upper(i) = j["upper"][static_cast<size_t>(i)].get<double>();
      if (r.lower(i) > r.upper(i)) fail("/lower/" + std::to_string(i) + ": exceeds the upper bound");
    }
    std::vector<Index> free;
    for (Index i = 0; i < n; ++i)
      if (r.upper(i) > r.lower(i)) free.push_back(i);
    if (free.size() > 16) fail("a box with more than 16 non-degenerate coordinates has too many corners; give a CSV file of points");
    for (long mask = 0; mask < (1L << free.size()); ++mask) {
      VectorXd p = r.lower;
      for (size_t b = 0; b < free.size(); ++b)
        if (mask & (1L << b)) p(free[b]) = r.upper(free[b]);
      r.points.push_back(p);
    }
    return r;
  }
  std::ifstream in(text);
  if (!in) fail("'" + text + "' is neither a JSON box nor a readable CSV file");
  r.fromFile = true;
  std::string line;
  int lineNo = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<std::string> cells;
    {
      std::stringstream ss(line);
      std::string cell;
      while (std::getline(ss, cell, ',')) cells.push_back(cell);
      if (line.back() == ',') cells.emplace_back();
    }
    // a cell is a number when strtod reads all of it (surrounding blanks aside)
    std::vector<double> v;
    std::vector<std::string> bad;
    for (const auto& cell : cells) {
      char* end = nullptr;
      const double x = std::strtod(cell.c_str(), &end);
      while (end && (*end == ' ' || *end == '\t')) ++end;
      if (end == cell.c_str() || *end != '\0')
        bad.push_back("'" + cell + "' is not a number");
      else if (!std::isfinite(x))
        bad.push_back("'" + cell + "' is not a finite number");
      else
        v.push_back(x);
    }
    // the first line is a header when none of its cells is a number (e.g. "position,velocity")
    if (lineNo == 1 && v.empty()) continue;
    const std::string where = text + ":" + std::to_string(lineNo) + ": ";
    if (!bad.empty()) fail(where + bad.front());
    if (static_cast<Index>(v.size()) != n)
      fail(where + "expected " + std::to_string(n) + " numbers (one per state), got " + std::to_string(v.size()));
    r.points.push_back(Eigen::Map<VectorXd>(v.data(), n));
  }
  if (r.points.empty()) fail(text + ": no start point");
  r.lower = r.points.front();
  r.upper = r.points.front();
  for (const auto& p : r.points) {
    r.lower = r.lower.cwiseMin(p);
    r.upper = r.upper.cwiseMax(p);
  }
  return r;
}

Outcome designHierarchy(const Request& req) {
  const auto t0 = std::chrono::steady_clock::now();
  const QuietLog quiet;  // the candidates' logs (shown with --verbose)
  if (!req.system.is_object() || !req.system.contains("system") || !req.system.contains("cost"))
    throw Error("design: the system file needs \"system\" and \"cost\" (a hierarchy file's, without controllers)");
  if (!(req.budgetMs > 0)) throw Error("design: --budget-ms must be > 0");
  if (req.maxLevels < 1) throw Error("design: --max-levels must be >= 1");
  Designing D(req);
  if (!req.system.at("system").is_object()) throw Error("design: /system: expected an object");
  D.n = static_cast<Index>(req.system["system"].value("state_bounds", Json::object()).value("lower", Json::array()).size());

  // 1. The system and the Child: LQR gain of the cost, a robust tube for W, the terminal set of the
  // LQR gain. A one-level probe gives the prediction model and every set of the Child.
  const Json x = req.system.at("system");
  VectorXd inside = VectorXd::Zero(D.n);
  if (x.contains("state_bounds")) {
    const Json sb = x["state_bounds"];
    for (Index i = 0; i < D.n; ++i) {
      auto bound = [&](const char* k, double dflt) {
        const Json& e = sb.value(k, Json::array());
        return e.is_array() && static_cast<Index>(e.size()) == D.n && e[static_cast<size_t>(i)].is_number() ? e[static_cast<size_t>(i)].get<double>() : dflt;
      };
      inside(i) = std::clamp(0.0, bound("lower", -1e300), bound("upper", 1e300));
    }
  }
  {
    // the model's sizes, and every check of the system the loader makes (errors name their pointers)
    const QuietLog quiet;
    const config::CheckResult cr = config::checkHierarchy(D.file({{"candidate", {{"type", "tmpc"}, {"horizon", 1}, {"ancillary", {{"lqr", {{"Q", req.system["cost"].value("Q", Json())}, {"R", req.system["cost"].value("R", Json())}}}}}}}}, inside, 1), req.baseDirectory);
    D.nu = cr.nu;
    D.linear = cr.linear;
    D.A = cr.A;
    D.B = cr.B;
  }
  const StartRegion region = readStartRegion(req.start, D.n);
  const std::vector<VectorXd>& pts = region.points;
  {
    const Json c = req.system.at("cost");
    D.Q = MatrixXd(D.n, D.n);
    D.R = MatrixXd(D.nu, D.nu);
    for (Index i = 0; i < D.n; ++i)
      for (Index j = 0; j < D.n; ++j) D.Q(i, j) = c.at("Q").at(static_cast<size_t>(i)).at(static_cast<size_t>(j)).get<double>();
    for (Index i = 0; i < D.nu; ++i)
      for (Index j = 0; j < D.nu; ++j) D.R(i, j) = c.at("R").at(static_cast<size_t>(i)).at(static_cast<size_t>(j)).get<double>();
  }
  try {  // every gain of the design is an LQR gain of (A, B)
    (void)control::dlqr(D.A, D.B, D.Q, D.R);
  } catch (const std::exception& e) {
    throw Error(std::string("design: no LQR gain stabilises the model's (A, B) at the origin with the cost's Q and R: (A, B) is not stabilisable, "
                            "or (A, Q) has an unobservable mode on the unit circle (") + e.what() + ")");
  }
  // The Child's gain: among LQR gains with R x {0.1, 1, 3, 10, 30, 100}, the one that leaves the largest
  // nominal input set V = U (-) K E (the room the Parents plan with) while E takes at most half the
  // room of X around the origin and the terminal set is not empty.
  std::optional<config::Setup> chosenProbe;
  double bestInput = -1.0, bestRho = 1.0;
  std::string childGainWhy;
  bool bestCompensate = false;
  for (const double rho : {0.1, 1.0, 3.0, 10.0, 30.0, 100.0})
   for (const bool comp : D.linear ? std::vector<bool>{false} : std::vector<bool>{true, false}) {
    D.childRho = rho;
    D.compensate = comp;
    config::Setup s;
    try {
      s = D.load({{"candidate", D.tmpc(1)}}, inside);
    } catch (const ConfigError& e) {
      if (e.pointer().rfind("/controllers", 0) != 0) throw;  // the system's own errors
      D.notes.push_back("Child gain with R x " + num(rho) + (comp ? " (compensated)" : "") + ": " + reasonOf(e));
      continue;
    } catch (const Error& e) {
      D.notes.push_back("Child gain with R x " + num(rho) + (comp ? " (compensated)" : "") + ": " + reasonOf(e));
      continue;
    }
    const hierarchy::LevelSpec& c = s.controllers.front().controller->level(0).spec();
    const std::string tried = "Child gain with R x " + num(rho) + (comp ? " (compensated)" : "");
    if (!c.terminal || c.terminal->isEmpty()) {
      D.notes.push_back(tried + ": empty terminal set");
      continue;
    }
    const VectorXd roomX = roomAround(s.system.X, VectorXd::Zero(D.n), 0.5);
    const auto& lr = s.controllers.front().report.levels.front();
    if (((lr.maxAbsE.array() > roomX.array()) && (roomX.array() < 1e6)).any()) {
      D.notes.push_back(tried + ": its tube " + str(lr.maxAbsE) + " takes more than half of X's room " + str(roomX));
      continue;
    }
    const VectorXd v = roomAround(c.V, c.vss, 1.0), u = roomAround(s.system.U, c.vss, 1.0);
    const double share = (v.array() / u.array()).minCoeff();
    if (share > bestInput + 1e-9) {
      bestInput = share;
      bestRho = rho;
      bestCompensate = comp;
      chosenProbe = std::move(s);
      childGainWhy = std::string(comp ? "with the matched-nonlinearity compensation (the error dynamics are linear); " : "") +
                     "of R x {0.1, 1, 3, 10, 30, 100} the one that leaves the largest nominal input set (" + num(100 * share) +
                     " % of U) with E within half of X's room: the Parents plan with that input";
    }
  }
  if (!chosenProbe) {
    std::string msg = "design: no Child gain (LQR, R x 0.1 to 100) leaves a nonempty terminal set with its tube within half of X's room; a smaller disturbance or larger state bounds are needed. Tried:";
    for (const auto& n : D.notes) msg += "\n  - " + n;
    throw Error(msg);
  }
  config::Setup& probe = *chosenProbe;
  D.childRho = bestRho;
  D.compensate = bestCompensate;
  for (size_t i = 0; i < pts.size(); ++i)
    if (!probe.system.X.contains(pts[i]))
      throw Error("design: start point " + str(pts[i]) + " lies outside the state bounds X; enlarge /system/state_bounds to start there");
  const hierarchy::LevelSpec child = probe.controllers.front().controller->level(0).spec();
  if (!child.terminal || child.terminal->isEmpty())
    throw Error("design: the Child's terminal set is empty: its tube (" + str(probe.controllers.front().report.levels.front().maxAbsE) +
                ") leaves no room in X and U; a smaller disturbance or larger bounds are needed");
  // (A - I) r + B v = 0 for some v: r is a steady state of the prediction model
  auto steady = [&](const VectorXd& r) {
    const VectorXd res = (D.A - MatrixXd::Identity(D.n, D.n)) * r;
    const VectorXd v = D.B.completeOrthogonalDecomposition().solve(-res);
    return (res + D.B * v).norm() <= 1e-9 * (1 + r.norm());
  };
  // Which start points no controller could start from: no input sequence in U steers them into the
  // Child's terminal set within kReachHorizon steps inside X (one LP each, no tube, no tightening).
  auto reachNote = [&]() -> std::string {
    if (!D.linear) return "";
    sets::LinearMpcSpec spec;
    spec.A = child.A;
    spec.B = child.B;
    spec.horizon = 300;
    spec.stateSet = probe.system.X;
    spec.inputSet = probe.system.U;
    spec.terminalSet = child.terminal;
    std::string bad;
    for (const auto& p : pts)
      if (!sets::rayShoot(spec, p, VectorXd::Zero(D.n), 1.0).feasible) bad += (bad.empty() ? "" : ", ") + str(p);
    if (bad.empty()) {  // reachable without tubes: is the Child's tube what stops it?
      sets::LinearMpcSpec tubed = design::mpcSpec(child, true);
      tubed.horizon = 300;
      for (const auto& p : pts)
        if (!sets::rayShoot(tubed, p, VectorXd::Zero(D.n), 1.0).feasible) bad += (bad.empty() ? "" : ", ") + str(p);
      if (!bad.empty())
        return "design: no tube MPC can start at " + bad + ": even with horizon 300 the problem tightened by the Child's tube (|e| <= " +
               str(probe.controllers.front().report.levels.front().maxAbsE) +
               ") is infeasible there, though the untightened one is not: the point lies closer to the bounds than the tube allows; "
               "a start farther inside, a smaller disturbance or a larger state box would help";
      return "";
    }
    return bad.empty() ? std::string()
                       : "design: no controller can start at " + bad +
                             ": no input sequence in U steers it into the Child's terminal set within 300 steps inside X (an LP without tubes), "
                             "so no number of levels or decisions helps; a larger input range or state box would";
  };
  // A design failure: the reason no controller can start there when that is the reason, else `msg`.
  auto failure = [&](const std::string& msg) {
    const std::string note = reachNote();
    return Error(note.empty() ? msg : note);
  };
  auto why = [](std::vector<Choice>& v, std::string what, std::string value, std::string reason) {
    v.push_back({std::move(what), std::move(value), std::move(reason)});
  };

  // 2. The conventional TMPC: the Child's design with the shortest horizon from which every start
  // point is feasible (doubling, then bisection on ray-shooting LPs).
  sets::LinearMpcSpec tSpec = design::mpcSpec(child, true);
  std::function<bool(int)> tmpcCovers = [&](int N) {
    tSpec.horizon = N;
    return reach(tSpec, child.target, pts).margin >= kFeasible;
  };
  std::optional<int> tmpcN;
  int maxTmpc = kMaxTmpcHorizon;
  if (!D.linear) {
    // a nonlinear TMPC's feasible region is not a polytope: its first problem is solved from every
    // start point (the horizon search of `pcmpc horizon`)
    maxTmpc = 64;
    // (infeasible counts too: an inflated first solve is no start)
    tmpcCovers = [&](int N) {
      config::Setup s = D.load({{"candidate", D.tmpc(N)}}, inside);
      auto& c = *s.controllers.front().controller;
      for (const auto& p : pts) {
        c.reset();
        c.step(0, p);
        if (c.stats().front().fallbacks != 0 || c.stats().front().infeasible != 0) return false;
      }
      return true;
    };
  }
  // the interior of the region for a nonlinear top: kInteriorSamples uniform points of its box
  std::vector<VectorXd> interior;
  if (!D.linear && !region.fromFile) {
    std::mt19937_64 g(1);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    for (int i = 0; i < kInteriorSamples; ++i) {
      VectorXd p(D.n);
      for (Index j = 0; j < D.n; ++j) p(j) = region.lower(j) + U(g) * (region.upper(j) - region.lower(j));
      interior.push_back(p);
    }
  }
  auto interiorFails = [&](int N) {  // the first interior point whose first problem fails, or -1
    config::Setup s = D.load({{"candidate", D.tmpc(N)}}, inside);
    auto& c = *s.controllers.front().controller;
    for (size_t i = 0; i < interior.size(); ++i) {
      c.reset();
      c.step(0, interior[i]);
      if (c.stats().front().fallbacks != 0 || c.stats().front().infeasible != 0) return static_cast<long>(i);
    }
    return -1L;
  };
  {
    int hi = 2;
    while (hi <= maxTmpc && !tmpcCovers(hi)) hi *= 2;
    if (hi <= maxTmpc || tmpcCovers(maxTmpc)) {
      hi = std::min(hi, maxTmpc);
      tmpcN = smallest(std::max(1, hi / 2), hi, tmpcCovers);
      // a nonlinear top: the horizon found from the region's points must also start from the
      // interior samples; else it grows until it does
      while (tmpcN && !interior.empty() && interiorFails(*tmpcN) >= 0) {
        if (*tmpcN >= maxTmpc) {
          D.notes.push_back("the conventional TMPC cannot start from every sampled interior point with a horizon up to " +
                            std::to_string(maxTmpc) + "; the file has none");
          tmpcN.reset();
          break;
        }
        tmpcN = std::min(maxTmpc, *tmpcN + std::max(1, *tmpcN / 4));
      }
    } else {
      D.notes.push_back("the conventional TMPC cannot start from every point with a horizon up to " + std::to_string(maxTmpc) +
                        "; the file has none");
    }
  }

  // 3. Search, from the decision budget down: the levels (Parents bottom-up until the top reaches
  // every start point), then a timing run; a design over the budget is redone with fewer decisions.
  int decisions = req.maxDecisions;
  std::optional<Outcome> best;
  std::string lastFailure;
  double fastest = std::numeric_limits<double>::infinity();
  int nextDecisions = decisions;
  for (int attempt = 0; attempt < 4 && !best; ++attempt, decisions = nextDecisions) {
    std::vector<ParentChoice> parents;
    int secondaryN = 0, childN = 0;
    int levels = 0;
    std::vector<Choice> childWhy, secWhy;
    why(childWhy, "gain", "LQR with R x " + num(D.childRho) + ": " + str(child.K), childGainWhy);
    why(childWhy, "tube", D.childTube()["designer"].get<std::string>() + ", |e| <= " + str(probe.controllers.front().report.levels.front().maxAbsE),
        D.n == 2 ? "the minimal robust invariant set of A + B K for W (outer approximation, epsilon 0.01)"
                 : "fixed facet directions keep the corridor's rows bounded in " + std::to_string(D.n) + " dimensions");
    if (tmpcN && *tmpcN <= decisions) {
      levels = 1;  // the Child's own reach (as a TMPC) covers the region within the budget
    } else if (!D.linear) {
      throw Error("design: nonlinear models are designed with linear Parents only when the conventional TMPC's reach is known; this model has no linear structure");
    } else if (req.maxLevels < 2) {
      throw failure("design: one level does not reach every start point within " + std::to_string(decisions) +
                  " decisions (the TMPC needs horizon " + (tmpcN ? std::to_string(*tmpcN) : ">" + std::to_string(kMaxTmpcHorizon)) +
                  "); allow Parents (--max-levels 2 or more) or more decisions (--decisions " + (tmpcN ? std::to_string(*tmpcN) : std::string("above ") + std::to_string(kMaxTmpcHorizon)) + ")");
    }
    double lastMargin = -std::numeric_limits<double>::infinity();
    for (int l = 1; levels == 0; ++l) {
      if (l >= req.maxLevels) {
        std::string msg = "design: " + std::to_string(l) + " levels do not reach every start point (the top level's worst ray margin is " +
                          num(lastMargin) + ", need >= 0)";
        msg += "; would need: more levels (--max-levels " + std::to_string(l + 1) + "), more decisions per level (--decisions above " + std::to_string(decisions) + "), or, if the";
        msg += " start region lies near the state bounds, a larger state box";
        throw failure(msg);
      }
      ParentChoice p;
      p.rho = D.childRho * std::pow(100.0, l);
      const ParentChoice* below = parents.empty() ? nullptr : &parents.back();
      const int belowN = below ? below->horizon : 10;
      const int belowM = below ? below->updateEvery : 1;
      // the target: the level below's target moved toward the region (its terminal region is then
      // nearer the start), as far as the hand-over check allows
      const VectorXd centre = (region.lower + region.upper) / 2;
      // the level below's sets (the Child's for the first Parent), designed once for every trial
      config::Setup sBelow;
      const hierarchy::LevelSpec* lowSpec = &child;
      if (below) {
        sBelow = D.load({{"candidate", D.stack(parents, childN, secondaryN)}}, inside);
        lowSpec = &sBelow.controllers.front().controller->level(static_cast<int>(parents.size())).spec();
      }
      bool placed = false;
      for (const double moveShare : l == 1 ? std::vector<double>{0.0} : std::vector<double>{0.0, 0.25, 0.5}) {
        for (int shrink = 0; shrink < 4 && !placed; ++shrink) {
          p.beta = 0.3 * std::pow(0.5, shrink);
          p.target = below ? VectorXd(below->target + moveShare * (centre - below->target)) : VectorXd::Zero(D.n);
          if (!steady(p.target)) break;  // a target no input holds (e.g. a nonzero velocity): not a candidate
          // the tube: the largest positively invariant set of A + B K_l inside the room around the
          // target (half of it) and with |K e| within a share of the level below's input room
          std::vector<ParentChoice> trial = parents;
          p.horizon = belowN + belowM + 2;
          p.blocking = 1;
          p.updateEvery = belowM;
          if (!lowSpec->X.contains(p.target)) continue;
          const VectorXd box = roomAround(lowSpec->X, p.target, kTubeRoomShare);
          const VectorXd input = roomAround(lowSpec->V, lowSpec->vss, p.beta);
          if ((box.array() <= 0).any() || (input.array() <= 0).any()) continue;
          if (D.n <= 4) {
            p.tube = {{"designer", "max-invariant"}, {"options", {{"box", vec(box)}, {"input", vec(input)}}}};
          } else {
            // rpi-directions against a fictitious disturbance, scaled so that the tube fits the room
            // (a template tube scales linearly with its disturbance)
            const VectorXd d0 = 0.01 * box;
            p.tube = {{"designer", "rpi-directions"}, {"options", {{"disturbance", {{"lower", vec(-d0)}, {"upper", vec(d0)}}}}}};
            trial.push_back(p);
            config::Setup s0;
            try {
              s0 = D.load({{"candidate", D.stack(trial, std::max(childN, 2), std::max(secondaryN, 2))}}, inside);
            } catch (const Error& e) {
              D.notes.push_back("parent " + std::to_string(l) + ": template tube not designed: " + reasonOf(e));
              continue;
            }
            const auto& lr = s0.controllers.front().report.levels.front();
            double scale = 1e300;
            for (Index i = 0; i < D.n; ++i)
              if (lr.maxAbsE(i) > 0) scale = std::min(scale, box(i) / lr.maxAbsE(i));
            for (Index i = 0; i < lr.maxAbsKe.size(); ++i)
              if (lr.maxAbsKe(i) > 0) scale = std::min(scale, input(i) / lr.maxAbsKe(i));
            const VectorXd d = 0.95 * scale * d0;
            p.tube = {{"designer", "rpi-directions"}, {"options", {{"disturbance", {{"lower", vec(-d)}, {"upper", vec(d)}}}}}};
            trial.pop_back();
          }
          trial.push_back(p);
          config::Setup s;
          try {
            s = D.load({{"candidate", D.stack(trial, std::max(childN, 10), std::max(secondaryN, 10))}}, inside);
          } catch (const Error& e) {
            D.notes.push_back("parent " + std::to_string(l) + " with target " + str(p.target) + " and input share " + num(p.beta) +
                              ": " + reasonOf(e));
            continue;
          }
          auto& ctl = *s.controllers.front().controller;
          const hierarchy::LevelSpec up = ctl.level(static_cast<int>(trial.size())).spec();
          if (!up.terminal || up.terminal->isEmpty()) continue;
          // paper eq. (EP_stability): r (+) E of this level inside the reach of the controller that
          // takes over (the secondary under the first Parent: its shortest horizon that shows it)
          if (l == 1) {
            hierarchy::LevelSpec sec = ctl.secondary()->spec();
            int Ns = 0;
            for (int N = 2; N <= kMaxSecondaryHorizon && Ns == 0; ++N) {
              sec.horizon = N;
              if (design::epStability(up, sec).shown) Ns = N;
            }
            if (Ns == 0) {
              D.notes.push_back("first Parent with input share " + num(p.beta) + ": r (+) E not steerable by the secondary within horizon " +
                                std::to_string(kMaxSecondaryHorizon) + "; smaller tube");
              continue;
            }
            secondaryN = Ns;
            childN = std::max(Ns, 10);
          } else {
            const design::EpStability ep = design::epStability(up, ctl.level(static_cast<int>(trial.size()) - 1).spec());
            if (!ep.shown) {
              D.notes.push_back("parent " + std::to_string(l) + " with target " + str(p.target) + " and input share " + num(p.beta) +
                                ": " + ep.reason);
              continue;
            }
          }
          // horizon and blocking: the finest blocking (at most 4^l: slower levels plan coarser) whose
          // decision count fits the budget and whose reach covers every start point; else the
          // farthest reach, and a level above
          sets::LinearMpcSpec spec = design::mpcSpec(up, true);
          const int lowerN = l == 1 ? childN : parents.back().horizon;
          const int lowerM = l == 1 ? 1 : parents.back().updateEvery;
          double bestMargin = -std::numeric_limits<double>::infinity();
          ParentChoice chosen = p;
          bool covers = false;
          for (const int r : kBlockings) {
            if (r > static_cast<int>(std::pow(4, l))) break;
            const int M = updatePeriod(r, lowerM, r * decisions - lowerN);
            if (M == 0) continue;
            auto marginAt = [&](int d) {
              spec.horizon = r * d;
              spec.blocking = r;
              return reach(spec, up.target, pts).margin;
            };
            const double m = marginAt(decisions);
            if (m > bestMargin) {
              bestMargin = m;
              chosen.horizon = r * decisions;
              chosen.blocking = r;
              chosen.updateEvery = M;
            }
            if (m >= kFeasible) {
              const int dmin = std::max(1, (lowerN + M) / r + 1);
              const int d = dmin >= decisions ? decisions : smallest(dmin, decisions, [&](int dd) { return marginAt(dd) >= kFeasible; });
              chosen.horizon = r * d;
              chosen.blocking = r;
              chosen.updateEvery = updatePeriod(r, lowerM, r * d - lowerN);
              chosen.margin = marginAt(d);
              covers = chosen.updateEvery > 0;
              if (covers) break;
            }
          }
          if (!covers) chosen.margin = bestMargin;
          chosen.why.clear();
          why(chosen.why, "gain", "LQR with R x " + num(p.rho) + ": " + str(up.K),
              "slower than the level below (R grows by 100 per level from the Child's): a larger invariant tube for the same input share");
          why(chosen.why, "tube", chosen.tube["designer"].get<std::string>() + ", |e| <= " + str(s.controllers.front().report.levels.front().maxAbsE),
              (D.n <= 4 ? std::string("largest positively invariant set of A + B K in a fifth of the room around the target (")
                        : std::string("robust invariant template polytope for a fictitious disturbance, scaled to a fifth of the room around the target (")) +
                  str(box) + ") with |K e| <= " + num(p.beta) + " of the input room below");
          why(chosen.why, "target", str(p.target),
              l == 1 ? "the origin: the hand-over to the secondary happens there"
                     : moveShare == 0 ? std::string("the level below's: the plan ends where the level below's does, so the trajectory does not stop halfway")
                                      : "moved " + num(moveShare) + " of the way from the level below's target toward the start region (the hand-over check failed nearer)");
          why(chosen.why, "horizon, blocking", std::to_string(chosen.horizon) + ", " + std::to_string(chosen.blocking),
              std::to_string(chosen.horizon / chosen.blocking) + " decisions (budget " + std::to_string(decisions) + "); " +
                  (covers ? "the shortest that reaches every start point (worst ray margin " + num(chosen.margin) + ")"
                          : "the farthest reach at this level (worst ray margin " + num(chosen.margin) + "): a level above is needed"));
          why(chosen.why, "update period", std::to_string(chosen.updateEvery),
              "a multiple of the level below's (" + std::to_string(lowerM) + ") and below N - N_below = " +
                  std::to_string(chosen.horizon - lowerN));
          why(chosen.why, "terminal set", "max-invariant of its own gain around the target", "used while it is the top level");
          if (!covers && l >= 2 && chosen.margin <= lastMargin + 1e-3 * (1 + std::abs(lastMargin)))
            throw failure("design: parent " + std::to_string(l) + " reaches no farther than the level below (worst ray margin " + num(chosen.margin) +
                        " against " + num(lastMargin) + "): more levels do not help; a larger state box (when the region lies near the bounds)"
                        " or more decisions per level (--decisions above " + std::to_string(decisions) + ") would be needed");
          lastMargin = chosen.margin;
          parents.push_back(chosen);
          placed = true;
          if (covers) levels = l + 1;
        }
        if (placed) break;
      }
      if (!placed)
        throw failure("design: no parent " + std::to_string(l) + " found whose tube fits and whose hand-over check holds (tried input shares 0.3 to 0.0375); notes: " +
                    (D.notes.empty() ? std::string("none") : D.notes.back()));
    }
    if (levels >= 2) {
      why(childWhy, "horizon", std::to_string(childN), "the secondary's or 10, the larger: at least the horizon of the controller it hands over to, and 10 steps of look-ahead");
      why(secWhy, "horizon", std::to_string(secondaryN), "the shortest horizon whose controllable set holds r (+) E of the first Parent (paper eq. EP_stability)");
      why(secWhy, "terminal set", "max-invariant of the LQR gain", "the Child's tube and gain, as the paper's secondary TMPC");
    }

    // 4. The file, loaded as a whole: the certificates
    Json controllers = Json::object();
    if (tmpcN) controllers["tmpc"] = D.tmpc(*tmpcN);
    controllers["designed"] = levels == 1 ? D.tmpc(*tmpcN) : D.stack(parents, childN, secondaryN);
    VectorXd worst = pts.front();
    for (const auto& p : pts)
      if (p.norm() > worst.norm()) worst = p;
    const int topN = levels == 1 ? *tmpcN : parents.back().horizon;
    const int steps = (3 * topN + 1) / 2 + std::max(childN, 10) + 20;  // time to reach the target region, with room
    Json cfg = D.file(controllers, worst, steps);
    if (!region.fromFile)  // Monte Carlo runs start anywhere in the box (convex: its corners are checked)
      cfg["simulation"]["x0_region"] = {{"lower", vec(region.lower)}, {"upper", vec(region.upper)}};
    cfg["description"] = "Designed by `pcmpc design` for the start region " + str(region.lower) + " .. " + str(region.upper) +
                         " and a budget of " + num(req.budgetMs) + " ms per step: " +
                         (levels == 1 ? std::string("a TMPC suffices") : std::to_string(levels) + " levels") +
                         (req.system.contains("description") && req.system["description"].is_string() ? " (" + req.system["description"].get<std::string>() + ")" : "");
    config::Setup s = [&] {
      const QuietLog quiet;
      return config::loadSetup(cfg, req.baseDirectory);
    }();
    Outcome o;
    o.levels = levels;
    o.hierarchy = cfg;
    o.notes = D.notes;
    for (const auto& w : s.warnings) o.notes.push_back("start-up warning: " + w);
    for (auto& c : s.controllers) {
      const auto& rep = c.report;
      for (const auto& lr : rep.levels) {
        const bool cert = lr.tube.certificate.robustlyInvariant;
        o.checks.push_back({c.name + " / " + lr.name + ": tube certificate (A_K E (+) W inside E)", cert,
                            std::to_string(lr.tube.certificate.facets) + " facets, worst excess " + num(lr.tube.certificate.worstExcess) +
                                "; guarantee " + tube::toString(lr.tube.guarantee.state) +
                                (lr.tube.guarantee.note.empty() ? std::string() : " (" + lr.tube.guarantee.note + ")")});
        if (lr.epStability)
          o.checks.push_back({c.name + " / " + lr.name + ": hand-over (paper eq. EP_stability) against " + lr.epStability->checkedAgainst,
                              lr.epStability->shown,
                              lr.epStability->shown ? std::to_string(lr.epStability->verticesChecked) + " vertices of r (+) E steerable in " +
                                                          std::to_string(lr.epStability->horizon) + " steps"
                                                    : lr.epStability->reason});
      }
      auto& ctl = *c.controller;
      const hierarchy::LevelSpec& top = ctl.level(ctl.numLevels() - 1).spec();
      if (top.linear) {
        const Reach rr = reach(design::mpcSpec(top, true), top.target, pts);
        o.checks.push_back({c.name + ": every start point in the top level's feasible region (" + std::to_string(pts.size()) + " ray-shooting LPs)",
                            rr.margin >= kFeasible,
                            "worst margin " + num(rr.margin) + (rr.worst >= 0 ? " at " + str(pts[static_cast<size_t>(rr.worst)]) : std::string())});
      }
      else if (tmpcN && ctl.numLevels() == 1) {
        // sampled, not certified: a nonlinear problem's feasible region is no polytope
        const long bad = interior.empty() ? -1L : interiorFails(*tmpcN);
        o.checks.push_back({c.name + ": every start point feasible, sampled (its first nonlinear problem solved from each of the " +
                                std::to_string(pts.size()) + " region points and " + std::to_string(interior.size()) +
                                " uniform points of the region, seed 1; the region is sampled, not certified)",
                            tmpcCovers(*tmpcN) && bad < 0,
                            "horizon " + std::to_string(*tmpcN) + (bad >= 0 ? ", fails at " + str(interior[static_cast<size_t>(bad)]) : std::string())});
        if (c.name == "designed") o.regionGuarantee = "sampled";
      }
      if (ctl.numLevels() > 1)
        o.checks.push_back({c.name + ": nesting (M_l < N_l - N_(l-1), update periods nest, tightened sets nonempty)", true, "checked by the loader"});
    }
    // 5. Timing: short closed-loop runs from the farthest start points
    std::vector<VectorXd> starts = pts;
    std::sort(starts.begin(), starts.end(), [](const VectorXd& a, const VectorXd& b) { return a.norm() > b.norm(); });
    if (starts.size() > 4) starts.resize(4);
    for (auto& c : s.controllers) o.timing.push_back(timeController(s, *c.controller, starts, steps));
    const Timing& dt = *std::find_if(o.timing.begin(), o.timing.end(), [](const Timing& t) { return t.controller == "designed"; });
    if (dt.p99Ms > req.budgetMs) {
      if (dt.p99Ms < fastest) {
        fastest = dt.p99Ms;
        lastFailure = "the fastest design found (" + std::to_string(decisions) + " decisions per level, " + std::to_string(levels) +
                      (levels == 1 ? " level" : " levels") + ") takes " + num(dt.p99Ms) + " ms per step (p99)";
      }
      D.notes.push_back("the design with " + std::to_string(decisions) + " decisions per level takes " + num(dt.p99Ms) +
                        " ms per step (p99), over the budget of " + num(req.budgetMs) + " ms: fewer decisions");
      if (decisions <= 4) break;
      // 40 % fewer decisions, or at once the count the budget suggests (time roughly proportional)
      nextDecisions = std::max(4, std::min(decisions * 3 / 5, static_cast<int>(decisions * req.budgetMs / dt.p99Ms)));
      continue;
    }
    if (levels >= 2) {
      for (size_t i = parents.size(); i-- > 0;)
        o.design.push_back({"parent " + std::to_string(i + 1) + (i + 1 == parents.size() ? " (top)" : ""), parents[i].why});
      o.design.push_back({"child", childWhy});
      o.design.push_back({"secondary", secWhy});
    } else {
      why(childWhy, "horizon", std::to_string(*tmpcN), "the Child alone (a TMPC) reaches every start point with this horizon, within the budget");
      o.design.push_back({"designed (a TMPC)", childWhy});
    }
    if (tmpcN) {
      std::vector<Choice> tw;
      why(tw, "horizon", std::to_string(*tmpcN),
          D.linear ? "the shortest from which every start point is feasible (ray-shooting LPs)"
                   : "the shortest whose first problem is solved from every start point (nonlinear: no LP region)");
      why(tw, "gain, tube, terminal set", "the Child's", "the conventional baseline the paper compares with");
      o.design.push_back({"tmpc (baseline)", tw});
    }
    best = std::move(o);
  }
  if (!best)
    throw Error("design: no design meets the budget of " + num(req.budgetMs) + " ms per step: " + lastFailure +
                "; a budget of at least that (on this machine, which may be loaded: timing is measured, not predicted), or a faster machine, would be needed");
  for (const auto& c : best->checks)
    if (!c.holds) throw Error("design: a certificate does not hold: " + c.what + ": " + c.detail);
  best->start = region;
  best->designSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return *best;
}

Json toJson(const Outcome& o) {
  Json j = {{"hierarchy", o.hierarchy}, {"levels", o.levels}, {"notes", o.notes}, {"design_seconds", o.designSeconds}};
  Json design = Json::array();
  for (const auto& l : o.design) {
    Json choices = Json::array();
    for (const auto& c : l.choices) choices.push_back({{"what", c.what}, {"value", c.value}, {"reason", c.reason}});
    design.push_back({{"name", l.name}, {"choices", choices}});
  }
  j["design"] = design;
  Json checks = Json::array();
  for (const auto& c : o.checks) checks.push_back({{"what", c.what}, {"holds", c.holds}, {"detail", c.detail}});
  j["checks"] = checks;
  Json timing = Json::array();
  for (const auto& t : o.timing)
    timing.push_back({{"controller", t.controller}, {"median_ms", t.medianMs}, {"mean_ms", t.meanMs}, {"p99_ms", t.p99Ms}, {"max_ms", t.maxMs},
                      {"runs", t.runs}, {"steps", t.steps}});
  j["timing"] = timing;
  Json pts = Json::array();
  for (const auto& p : o.start.points) pts.push_back(vec(p));
  j["start_points"] = pts;
  j["region_guarantee"] = o.regionGuarantee;
  return j;
}

}  // namespace pcmpc::autodesign
