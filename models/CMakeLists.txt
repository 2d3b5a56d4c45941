pcmpc_add_plugin(NAME linear FAMILY model SOURCES linear/plugin.cpp)
pcmpc_add_plugin(NAME double-integrator FAMILY model SOURCES double-integrator/plugin.cpp)
pcmpc_add_plugin(NAME cs2-sine FAMILY model SOURCES cs2-sine/plugin.cpp)
pcmpc_add_plugin(NAME cart-pole FAMILY model SOURCES cart-pole/plugin.cpp)
