// Embedding a pcmpc controller in your own control loop (docs/composing-hierarchies.md,
// "In your own loop"). Set up once -- sets, tubes, gains, solvers: the expensive part -- then at
// each sampling instant: measure x_k, call StackController::step, apply the returned u_k.
// Here the "plant" is the hierarchy's own system model with a disturbance uniform in W; on a real
// machine it is the machine.
//
// Usage: pcmpc-embed-example HIERARCHY.json [CONTROLLER]
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include <spdlog/spdlog.h>

#include "config/hierarchy.hpp"
#include "hierarchy/stack.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s HIERARCHY.json [CONTROLLER]\n", argv[0]);
    return 2;
  }
  spdlog::set_level(spdlog::level::warn);  // pcmpc logs through spdlog: warnings only, as the command
  try {
    const std::string path = argv[1];
    const std::string name = argc > 2 ? argv[2] : "parent-child";
    // 1. Set up once. Errors name their JSON pointer (pcmpc::ConfigError).
    const std::string dir = std::filesystem::path(path).parent_path().string();
    pcmpc::config::Setup setup = pcmpc::config::loadSetup(pcmpc::json::readFile(path), dir, {name});
    pcmpc::hierarchy::StackController& controller = *setup.controllers.front().controller;
    const pcmpc::config::System& sys = setup.system;
    std::unique_ptr<pcmpc::model::ModelData> plant = sys.model->createData();
    const auto [wLo, wHi] = sys.W.boundingBox();
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> unit(0.0, 1.0);

    Eigen::VectorXd x = setup.simulation.x0;
    double worstMs = 0.0, outsideX = 0.0, outsideU = 0.0;
    controller.reset();
    pcmpc::hierarchy::StepRecord step;  // reused by every step (its buffers keep their sizes)
    for (long k = 0; k < setup.simulation.steps; ++k) {
      // 2. Measure x_k and ask for u_k. One call solves every level that is due at k.
      const auto t0 = std::chrono::steady_clock::now();
      controller.step(k, x, step);
      worstMs = std::max(worstMs, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      outsideX = std::max(outsideX, sys.X.distance(x));
      outsideU = std::max(outsideU, sys.U.distance(step.u));
      // 3. Apply u_k; the plant moves on (here: its model plus a disturbance in W).
      sys.model->calc(*plant, x, step.u);
      Eigen::VectorXd w(x.size());
      for (Eigen::Index i = 0; i < w.size(); ++i) w(i) = wLo(i) + (wHi(i) - wLo(i)) * unit(rng);
      x = plant->xnext + w;
      if (k % 10 == 0) std::printf("k=%3ld phase %-9s u = %+.4g\n", k, step.phaseName().c_str(), step.u(0));
    }
    // What the controller counted (the same counts as summary.json).
    int fallbacks = 0, tubeExits = 0, cut = 0;
    for (const auto& st : controller.stats()) {
      fallbacks += st.fallbacks;
      tubeExits += st.tubeViolations;
      cut += st.deadlineFallbacks;
    }
    std::printf("%d steps: largest distance outside X %.3g, outside U %.3g; tube exits %d, fallbacks %d, "
                "deadline fallbacks %d; slowest step %.3f ms\n",
                setup.simulation.steps, outsideX, outsideU, tubeExits, fallbacks, cut, worstMs);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
