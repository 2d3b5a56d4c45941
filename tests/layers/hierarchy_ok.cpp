// The control of Layers.*: hierarchy's own headers and those of the layers below compile in its view.
#include "hierarchy/stack.hpp"
#include "tube/tube_designer.hpp"
#include "sets/polytope.hpp"
int main() { return 0; }
