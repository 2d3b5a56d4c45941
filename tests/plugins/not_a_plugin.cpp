// Test library "not a plugin": built as pcmpc-model-double-integrator.so in a folder of its own
// (tests/CMakeLists.txt), the name of an installed plugin, but no pcmpc plugin: it exports nothing
// of the plugin API. Its static initialiser writes "ran" to the file named by
// $PCMPC_TEST_UNTRUSTED_MARKER (when set): evidence that pcmpc loaded it. test_plugin_safety puts
// its folder in a hierarchy file's plugin_paths, which must not be loaded unless allowed.
#include <cstdio>
#include <cstdlib>

namespace {
struct WritesAMarker {
  WritesAMarker() {
    if (const char* path = std::getenv("PCMPC_TEST_UNTRUSTED_MARKER")) {
      if (std::FILE* f = std::fopen(path, "w")) {
        std::fputs("ran\n", f);
        std::fclose(f);
      }
    }
  }
};
const WritesAMarker kMarker;
}  // namespace
