find_package(benchmark REQUIRED)
add_executable(bench_qp bench_qp.cpp)
target_link_libraries(bench_qp PRIVATE pcmpc_framework benchmark::benchmark)
add_dependencies(bench_qp pcmpc-qp-dense-active-set pcmpc-qp-ipopt)
