#include "cli/terminal_progress.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "util/progress.hpp"

namespace pcmpc::cli {

std::string formatDuration(double s) {
  char buf[64];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  } else if (s < 3600) {
    const long t = std::lround(s);
    std::snprintf(buf, sizeof buf, "%ld min %02ld s", t / 60, t % 60);
  } else {
    const long t = std::lround(s / 60);
    std::snprintf(buf, sizeof buf, "%ld h %02ld min", t / 60, t % 60);
  }
  return buf;
}

TerminalProgress::TerminalProgress(bool enabled) : active_(enabled && isatty(STDERR_FILENO)) {
  if (!active_) return;
  util::setProgressSink([this](const util::ProgressEvent& e) {
    const std::lock_guard<std::mutex> lock(m_);
    if (!e.done) {
      stage_ = e.what;
      stageStart_ = std::chrono::steady_clock::now();
      return;  // drawn by the ticker once it has lasted a moment (no flicker for quick stages)
    }
    if (drawn_) std::fprintf(stderr, "\r\033[K");
    drawn_ = false;
    if (e.seconds >= 1.0) std::fprintf(stderr, "  %s: %s\n", e.what.c_str(), formatDuration(e.seconds).c_str());
    if (e.what == stage_) stage_.clear();
  });
  ticker_ = std::thread([this] { tick(); });
}

TerminalProgress::~TerminalProgress() {
  if (!active_) return;
  util::setProgressSink({});
  {
    const std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  cv_.notify_all();
  ticker_.join();
}

void TerminalProgress::redraw() {
  if (stage_.empty()) return;
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - stageStart_).count();
  if (s < 0.5) return;
  std::fprintf(stderr, "\r\033[K  %s ... %s", stage_.c_str(), formatDuration(s).c_str());
  drawn_ = true;
  std::fflush(stderr);
}

void TerminalProgress::tick() {
  std::unique_lock<std::mutex> lock(m_);
  while (!stop_) {
    cv_.wait_for(lock, std::chrono::milliseconds(250));
    if (!stop_) redraw();
  }
}

void TerminalProgress::runs(const std::string& label, int done, int total) {
  if (!active_) return;
  const std::lock_guard<std::mutex> lock(m_);
  const auto now = std::chrono::steady_clock::now();
  if (!campaignStarted_) {
    campaignStarted_ = true;
    campaignStart_ = now;
    doneAtStart_ = done;
  }
  const double elapsed = std::chrono::duration<double>(now - campaignStart_).count();
  const int fresh = done - doneAtStart_;
  std::string rate = "", eta = "";
  if (fresh > 0 && elapsed > 0) {
    char buf[48];
    std::snprintf(buf, sizeof buf, ", %.2f runs/s", fresh / elapsed);
    rate = buf;
    eta = ", ETA " + formatDuration(elapsed / fresh * (total - done));
  }
  std::fprintf(stderr, "\r\033[K%s: %d/%d runs, %s elapsed%s%s%s", label.c_str(), done, total, formatDuration(elapsed).c_str(),
               rate.c_str(), done == total ? "" : eta.c_str(), done == total ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace pcmpc::cli
