// Unit: framework/hierarchy/stack -- heap allocations of StackController::step after warm-up
// (DESIGN section 8: set up once, allocate nothing per step): linear levels on the condensed
// dense solver (case study 1's TMPC and Parent-Child stack over 50 steps) and a nonlinear level
// under SQP (case study 2). The test binary replaces malloc,
// calloc and realloc (glibc's __libc_* do the work), which also catches Eigen's allocations (they
// bypass operator new). Not built under the sanitizers, which own malloc.
#include <gtest/gtest.h>

#include <cxxabi.h>
#include <dlfcn.h>
#include <execinfo.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "config/hierarchy.hpp"
#include "hierarchy/stack.hpp"
#include "sim/closed_loop.hpp"
#include "test_config.hpp"

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void __libc_free(void*);
}

namespace {
std::atomic<bool> gCounting{false};
std::atomic<long> gAllocations{0};
// PCMPC_ALLOC_TRACE=1: where the counted allocations come from (the first frames outside malloc)
const bool gTrace = std::getenv("PCMPC_ALLOC_TRACE") != nullptr;
constexpr int kFrames = 6;
struct Site {
  void* frames[kFrames];
};
Site gSites[200000];
std::atomic<long> gNumSites{0};
void record() {
  if (!gTrace) return;
  const long i = gNumSites++;
  if (i >= 200000) return;
  void* buf[kFrames + 2];
  const int n = backtrace(buf, kFrames + 2);
  for (int f = 0; f < kFrames; ++f) gSites[i].frames[f] = f + 2 < n ? buf[f + 2] : nullptr;
}
std::string symbol(void* a) {
  Dl_info info;
  if (!a || !dladdr(a, &info)) return "?";
  if (!info.dli_sname) {  // a hidden symbol: the object and the offset (nm -C OBJECT finds it)
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s+0x%lx", info.dli_fname ? info.dli_fname : "?",
                  static_cast<unsigned long>(static_cast<char*>(a) - static_cast<char*>(info.dli_fbase)));
    return buf;
  }
  int st = 0;
  char* d = abi::__cxa_demangle(info.dli_sname, nullptr, nullptr, &st);
  std::string out = st == 0 && d ? d : info.dli_sname;
  std::free(d);
  return out.substr(0, 110);
}
void report() {
  if (!gTrace) return;
  std::map<std::string, long> bySite;
  const long n = std::min<long>(gNumSites.load(), 200000);
  for (long i = 0; i < n; ++i) {
    std::string key;
    for (int f = 0; f < 3; ++f) key += symbol(gSites[i].frames[f]) + " <- ";
    ++bySite[key];
  }
  std::vector<std::pair<long, std::string>> v;
  for (auto& [k, c] : bySite) v.push_back({c, k});
  std::sort(v.rbegin(), v.rend());
  for (size_t i = 0; i < v.size() && i < 40; ++i) std::printf("%8ld  %s\n", v[i].first, v[i].second.c_str());
  gNumSites = 0;
}
}  // namespace

namespace {
void count() {
  if (!gCounting.load(std::memory_order_relaxed)) return;
  ++gAllocations;
  gCounting = false;  // backtrace may allocate
  record();
  gCounting = true;
}
}  // namespace

extern "C" {
void* malloc(size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  count();
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
}

using namespace pcmpc;

namespace {
// Allocations per step over steps [from, to) of the example's closed loop (its x0, no disturbance,
// the plant simulated outside the counted region).
struct Count {
  long allocations = 0;
  int steps = 0, warmUpSteps = 0;
};
Count countSteps(const std::string& example, const std::string& controller, int from, int to) {
  config::Setup s = config::loadSetup(json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/" + example), "", {controller});
  hierarchy::StackController& c = *s.controllers.front().controller;
  c.reset();
  auto data = s.system.model->createData();
  Eigen::VectorXd x = s.simulation.x0;
  Count out;
  hierarchy::StepRecord r;  // the caller's record, reused (StackController::step into it)
  std::vector<int> solves(c.stats().size(), 0);
  for (int k = 0; k < to; ++k) {
    gAllocations = 0;
    const long sitesBefore = gNumSites.load();
    gCounting = k >= from;
    c.step(k, x, r);
    gCounting = false;
    // a level's first two solves size its buffers (a secondary's come at the hand-over): such
    // steps are warm-up, whenever they happen
    bool warmUp = false;
    for (size_t l = 0; l < solves.size(); ++l) {
      const int now = c.stats()[l].solves;
      warmUp = warmUp || (solves[l] < 2 && now > solves[l]);
      solves[l] = now;
    }
    if (warmUp && k >= from) {
      ++out.warmUpSteps;
      gNumSites = sitesBefore;  // the trace shows the counted steps only
      std::printf("  step %d (%s): a level's first solves, %ld allocations (not counted)\n", k, r.phaseName().c_str(), gAllocations.load());
    } else if (k >= from) {
      if (gTrace && gAllocations.load()) std::printf("  step %d (%s): %ld\n", k, r.phaseName().c_str(), gAllocations.load());
      out.allocations += gAllocations.load();
      ++out.steps;
    }
    s.system.model->calc(*data, x, r.u);
    x = data->xnext;
  }
  std::printf("%s %s: %ld allocations in %d steps (%.1f per step)\n", example.c_str(), controller.c_str(), out.allocations,
              out.steps, static_cast<double>(out.allocations) / out.steps);
  report();
  return out;
}
}  // namespace

TEST(Allocations, CaseStudy1TmpcStepsAfterWarmUp) {
  const Count n = countSteps("cs1-linear.json", "tmpc", 10, 60);
  EXPECT_EQ(n.allocations, 0);
}
TEST(Allocations, CaseStudy1ParentChildStepsAfterWarmUp) {
  const Count n = countSteps("cs1-linear.json", "parent-child", 10, 60);
  EXPECT_EQ(n.allocations, 0);
}
// Nonlinear levels (SQP on a discrete-time model): case study 2 from step 8 on, its secondary, a
// nonlinear tube MPC on the Child's model. The Parent-Child phase is steps 0-5 and the hand-over
// step 6. Its first steps take paths for the first time, and these size their own buffers: the
// elastic QP of the infeasible corridor problems near x0, and the cold start after a fallback.
TEST(Allocations, CaseStudy2NonlinearLevelStepsAfterWarmUp) {
  const Count n = countSteps("cs2-nonlinear.json", "parent-child", 8, 40);
  EXPECT_EQ(n.steps, 32);
  EXPECT_EQ(n.allocations, 0);
}
// Beyond the paper: the planar quadrotor, 6 states and 2 inputs, its Parent-Child stack over 190 steps.
TEST(Allocations, QuadrotorParentChildStepsAfterWarmUp) {
  const Count n = countSteps("quadrotor-planar.json", "parent-child", 10, 200);
  EXPECT_GE(n.steps, 180);
  EXPECT_EQ(n.allocations, 0);
}
