# A controller in your own loop: examples/embed/embed_stack.cpp (built with the project; outside
# it, link pcmpc::framework from the installed CMake package: find_package(pcmpc)).
add_executable(pcmpc-embed-example embed_stack.cpp)
target_link_libraries(pcmpc-embed-example PRIVATE pcmpc_framework)
