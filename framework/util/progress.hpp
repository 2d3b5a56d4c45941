#pragma once
// Progress of long computations (set computations at start-up, campaigns), reported to a sink the
// application installs. The library itself prints nothing: without a sink a stage costs a clock
// read. The command line installs a terminal sink (framework/cli) that redraws one status line.
#include <chrono>
#include <functional>
#include <string>

namespace pcmpc::util {

/// What a sink is told: a stage begins (`done == false`) or ends (`done == true`, with its time).
struct ProgressEvent {
  std::string what;     ///< e.g. "parent-child/level 1: tube (mrpi-outer)"
  bool done = false;
  double seconds = 0;   ///< elapsed, when done
};

using ProgressSink = std::function<void(const ProgressEvent&)>;

/// Installs the process-wide sink (empty: none). Not for use while stages are running.
void setProgressSink(ProgressSink sink);

/// A stage of a long computation: announced when made, reported done when destroyed.
class ProgressStage {
 public:
  explicit ProgressStage(std::string what);
  ~ProgressStage();
  ProgressStage(const ProgressStage&) = delete;
  ProgressStage& operator=(const ProgressStage&) = delete;

 private:
  std::string what_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace pcmpc::util
