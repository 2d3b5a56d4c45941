// libFuzzer target: the JSON hierarchy loader and its validator.
// Contract under test: any byte string either builds a Setup or ends in a pcmpc::Error (a
// config::ConfigError names its JSON pointer). Any other exception, a crash, a sanitizer report,
// a hang or runaway memory is a bug; each one found becomes a case in tests/fuzz/regressions/.
#include <spdlog/spdlog.h>

#include <cstdint>
#include <cstdlib>
#include <string>

#include "config/hierarchy.hpp"
#include "util/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool quiet = [] {
    spdlog::set_level(spdlog::level::off);
    return true;
  }();
  (void)quiet;
  const std::string text(reinterpret_cast<const char*>(data), size);
  pcmpc::config::Json cfg;
  try {
    cfg = pcmpc::config::Json::parse(text);
  } catch (const pcmpc::config::Json::parse_error&) {
    return 0;  // not JSON: readFile reports it with its position, nothing else to test
  }
  try {
    const pcmpc::config::Setup s = pcmpc::config::loadSetup(cfg, "");
    (void)s;
  } catch (const pcmpc::Error&) {
    // the documented outcome for a bad file
  }
  return 0;
}
