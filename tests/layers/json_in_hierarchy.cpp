// Compiled like framework/hierarchy's sources (tests/CMakeLists.txt, Layers.*): nlohmann::json is
// refused in the layers listed in PCMPC_JSON_FREE_LAYERS, even though it is a system header.
#include "hierarchy/stack.hpp"
#include <nlohmann/json.hpp>
