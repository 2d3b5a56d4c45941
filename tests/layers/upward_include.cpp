// Compiled with the include view of framework/hierarchy (tests/CMakeLists.txt, Layers.*): a layer
// that includes a higher one (config sits above hierarchy) must fail to compile.
#include "hierarchy/stack.hpp"
#include "config/hierarchy.hpp"
