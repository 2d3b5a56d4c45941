// libFuzzer target: the hierarchy file's checks without the sets (config::checkHierarchy, what
// `pcmpc validate --no-sets` runs), from the text on: json::parseText, then every check but the
// set computations. Fast (no tube, set or LP), so it reaches deep into the file format.
// Contract under test: any byte string either passes or ends in a pcmpc::Error (syntax errors
// with their line and column, pcmpc::ConfigError with its JSON pointer). Any other exception, a
// crash, a sanitizer report, a hang or runaway memory is a bug; each one found becomes a case in
// tests/fuzz/regressions/ (replayed through this target and fuzz_config by scripts/sanitize.sh).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "config/hierarchy.hpp"
#include "fuzz_common.hpp"
#include "util/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pcmpc::fuzz::setUp();
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const pcmpc::json::Json cfg = pcmpc::json::parseText(text, "fuzz-input.json");
    const pcmpc::config::CheckResult r = pcmpc::config::checkHierarchy(cfg, "");
    if (r.controllers.empty()) std::abort();  // a file that passes has a controller to run
  } catch (const pcmpc::Error&) {
    // the documented outcome for a bad file
  }
  return 0;
}
