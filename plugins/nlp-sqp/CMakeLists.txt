pcmpc_add_plugin(NAME sqp FAMILY nlp SOURCES plugin.cpp sqp.cpp LIBRARIES pcmpc_goldfarb_idnani)
