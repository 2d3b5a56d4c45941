#include "util/progress.hpp"

#include <mutex>

namespace pcmpc::util {

namespace {
std::mutex& sinkMutex() {
  static std::mutex m;
  return m;
}
ProgressSink& sinkRef() {
  static ProgressSink s;
  return s;
}
void emit(const ProgressEvent& e) {
  const std::lock_guard<std::mutex> lock(sinkMutex());
  if (sinkRef()) sinkRef()(e);
}
}  // namespace

void setProgressSink(ProgressSink sink) {
  const std::lock_guard<std::mutex> lock(sinkMutex());
  sinkRef() = std::move(sink);
}

ProgressStage::ProgressStage(std::string what) : what_(std::move(what)), start_(std::chrono::steady_clock::now()) {
  emit({what_, false, 0.0});
}

ProgressStage::~ProgressStage() {
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  try {
    emit({what_, true, s});
  } catch (...) {  // a sink that throws must not end the program from a destructor
  }
}

}  // namespace pcmpc::util
