pcmpc_add_plugin(NAME sparse-ipm FAMILY qp SOURCES plugin.cpp riccati_ipm.cpp)
