#pragma once
// Shared set-up of the libFuzzer targets (fuzz_validate, fuzz_config).
#include <dlfcn.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <string>
#include <vector>

#include "plugin/registry.hpp"

namespace pcmpc::fuzz {

/// Once per process: no logging, and every plugin library on the registry's search path loaded
/// for the whole run, as in a long-lived host. Each input's registry then takes one more reference
/// to a loaded library instead of loading and relocating it anew and unloading it at the end
/// (under ASan, dlopen and dlclose took most of the time of an input that passes the checks).
inline void setUp() {
  static const bool done = [] {
    spdlog::set_level(spdlog::level::off);
    static std::vector<void*> pinned;
    const plugin::Registry registry;
    for (const std::string& dir : registry.searchPath()) {
      std::error_code ec;
      for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind("pcmpc-", 0) == 0 && e.path().extension() == ".so")
          if (void* h = dlopen(e.path().c_str(), RTLD_LAZY | RTLD_LOCAL)) pinned.push_back(h);
      }
    }
    return true;
  }();
  (void)done;
}

}  // namespace pcmpc::fuzz
