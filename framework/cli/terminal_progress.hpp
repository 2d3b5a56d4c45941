#pragma once
// The command's progress display on a terminal: one status line on stderr, redrawn in place, for
// set computations (what is being computed, elapsed time) and for campaigns (runs, rate, ETA).
// Stages that take a second or more leave a line with their time. Nothing is shown when stderr
// is not a terminal or with --no-progress.
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace pcmpc::cli {

class TerminalProgress {
 public:
  /// Installs itself as util's progress sink when `enabled` (and stderr is a terminal).
  explicit TerminalProgress(bool enabled);
  ~TerminalProgress();
  TerminalProgress(const TerminalProgress&) = delete;
  TerminalProgress& operator=(const TerminalProgress&) = delete;
  bool active() const { return active_; }
  /// Campaign progress: `done` of `total` runs. The first call gives the runs done before (a
  /// resumed campaign); rate and ETA count only the runs done since.
  void runs(const std::string& label, int done, int total);

 private:
  void redraw();  // holds m_
  void tick();
  bool active_ = false;
  std::mutex m_;
  std::condition_variable cv_;
  std::thread ticker_;
  bool stop_ = false;
  std::string stage_;
  std::chrono::steady_clock::time_point stageStart_, campaignStart_;
  bool campaignStarted_ = false, drawn_ = false;
  int doneAtStart_ = 0;
};

/// "1 h 02 min", "3 min 05 s", "12.3 s".
std::string formatDuration(double seconds);

}  // namespace pcmpc::cli
