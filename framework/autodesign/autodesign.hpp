#pragma once
// Automatic design of a Parent-Child hierarchy for a start region and a compute budget per step
// (`pcmpc design`; DESIGN.md section 10; the method is in docs/design.md). Given a system (model,
// X, U, W, cost) it chooses the levels, gains, tubes, targets, horizons, blocking, update periods
// and terminal sets, checks every choice with the start-up checks `validate` runs (tube
// certificates, paper eq. EP_stability, the nesting rules, ray-shooting LPs to every start point)
// and times the result in short closed-loop runs. It works above the config layer: every
// candidate is a hierarchy file that config::loadSetup designs.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "json/json.hpp"
#include "util/error.hpp"

namespace pcmpc::autodesign {

/// Where the closed loop may start: the corners of a box (a degenerate box, such as a segment at
/// zero velocity, has fewer distinct corners) or the points of a CSV file.
struct StartRegion {
  std::vector<Eigen::VectorXd> points;  ///< the points every design must start from
  Eigen::VectorXd lower, upper;         ///< the box (a CSV file: its points' bounding box)
  bool fromFile = false;
};

/// `text`: a JSON box {"lower": [...], "upper": [...]} with n entries each, or the path of a CSV
/// file with one start point of n numbers per line (a first line that is not numeric is a header).
/// pcmpc::Error naming the entry or the line otherwise.
StartRegion readStartRegion(const std::string& text, Eigen::Index n);

/// A mistake in the start region; `inArgument`: in the JSON box given on the command line (not in
/// a CSV file).
class RegionError : public Error {
 public:
  RegionError(const std::string& what, bool inArgument) : Error(what), inArgument_(inArgument) {}
  bool inArgument() const { return inArgument_; }

 private:
  bool inArgument_;
};

struct Request {
  /// A hierarchy file's "system" and "cost" (its other keys are ignored; no controllers needed).
  json::Json system;
  std::string baseDirectory;  ///< relative paths in the system (a disturbance file, plugins) start here
  /// --start: a JSON box or a CSV file (readStartRegion, once the model's size is known).
  std::string start;
  double budgetMs = 1.0;      ///< compute budget of one closed-loop step (p99 of the step latency)
  int maxLevels = 4;          ///< levels of the stack, the Child included
  int maxDecisions = 30;      ///< decisions per level at most (horizon / blocking); fewer when over the budget
};

/// One choice of a level and why it was made.
struct Choice {
  std::string what, value, reason;
};

struct LevelDesign {
  std::string name;  ///< "level 2 (top Parent)", "Child", "secondary", "tmpc"
  std::vector<Choice> choices;
};

/// A certificate of the design and whether it holds.
struct Check {
  std::string what;
  bool holds = false;
  std::string detail;
};

/// Step latency of a designed controller in short closed-loop runs from the region's points.
struct Timing {
  std::string controller;
  double medianMs = 0.0, p99Ms = 0.0, maxMs = 0.0, meanMs = 0.0;
  int runs = 0, steps = 0;
};

struct Outcome {
  json::Json hierarchy;            ///< a complete hierarchy file: "tmpc" (conventional) and "designed"
  int levels = 0;                  ///< levels of the designed controller (1: a TMPC suffices)
  std::vector<LevelDesign> design; ///< the designed controller's levels (top first), its secondary, the TMPC
  std::vector<Check> checks;       ///< every certificate (all hold, else designHierarchy throws)
  std::vector<Timing> timing;      ///< per controller
  std::vector<std::string> notes;  ///< what the search tried and dropped
  double designSeconds = 0.0;
  StartRegion start;               ///< the region as read
  /// How the designed controller's start from the whole region is shown: "certified" (linear top:
  /// ray-shooting LPs from every corner, the region convex) or "sampled" (a nonlinear top: its first
  /// problem solved from the corners and kInteriorSamples uniform interior points).
  std::string regionGuarantee = "certified";
};

/// The outcome as JSON: {"hierarchy", "levels", "design": [{"name", "choices": [{"what", "value",
/// "reason"}]}], "checks": [{"what", "holds", "detail"}], "timing": [{"controller", "median_ms",
/// "mean_ms", "p99_ms", "max_ms", "runs", "steps"}], "notes", "design_seconds", "start_points", "region_guarantee"}.
json::Json toJson(const Outcome& o);

/// Designs the hierarchy. Throws pcmpc::Error when the region cannot be covered within the budget
/// and the level cap; the message says what would be needed (more levels, a larger budget, a
/// larger state box). Never returns a partial design.
Outcome designHierarchy(const Request& r);

}  // namespace pcmpc::autodesign
