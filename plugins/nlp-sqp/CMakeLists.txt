pcmpc_add_plugin(NAME sqp FAMILY nlp SOURCES plugin.cpp sqp.cpp ../qp-dense-active-set/goldfarb_idnani.cpp)
