// libFuzzer target: the JSON hierarchy loader and its validator, sets included (slow: each input
// that passes the checks designs tubes and tightens sets; tests/fuzz/fuzz_validate.cpp is the fast
// target for the checks alone).
// Contract under test: any byte string either builds a Setup or ends in a pcmpc::Error (a
// pcmpc::ConfigError names its JSON pointer). Any other exception, a crash, a sanitizer report,
// a hang or runaway memory is a bug; each one found becomes a case in tests/fuzz/regressions/.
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
    // parseText, as readFile: every syntax error (and a number too large, 1e400) is a pcmpc::Error
    const pcmpc::json::Json cfg = pcmpc::json::parseText(text, "fuzz-input.json");
    const pcmpc::config::Setup s = pcmpc::config::loadSetup(cfg, "");
    (void)s;
  } catch (const pcmpc::Error&) {
    // the documented outcome for a bad file
  }
  return 0;
}
