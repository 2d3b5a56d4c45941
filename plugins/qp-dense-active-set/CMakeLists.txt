pcmpc_add_plugin(NAME dense-active-set FAMILY qp SOURCES plugin.cpp goldfarb_idnani.cpp)
