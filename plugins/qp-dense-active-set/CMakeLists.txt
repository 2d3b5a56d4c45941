# The Goldfarb-Idnani dual active-set method: an internal library that the QP plugin and the SQP
# plugin both link (built once, hidden in each plugin).
add_library(pcmpc_goldfarb_idnani STATIC goldfarb_idnani.cpp)
set_target_properties(pcmpc_goldfarb_idnani PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(pcmpc_goldfarb_idnani PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pcmpc_goldfarb_idnani PUBLIC pcmpc::framework)

pcmpc_add_plugin(NAME dense-active-set FAMILY qp SOURCES plugin.cpp LIBRARIES pcmpc_goldfarb_idnani)
