add_library(pcmpc_framework SHARED
  control/lqr.cpp
  control/condensing.cpp
  sets/lp.cpp
  sets/polytope.cpp
  sets/mrpi.cpp
  sets/invariant.cpp
  sets/controllable.cpp
  sets/zonotope.cpp
  sets/template_rpi.cpp
  tube/certificate.cpp
  tube/model_error.cpp
  util/error.cpp
  util/progress.cpp
  json/json.cpp
  plugin/registry.cpp
  model/model.cpp
  model/checked_model.cpp
  model/continuous.cpp
  solver/qp.cpp
  solver/ocp_qp.cpp
  hierarchy/level.cpp
  hierarchy/stack.cpp
  design/designer.cpp
  io/report_json.cpp
  config/hierarchy.cpp
  sim/closed_loop.cpp
  sim/montecarlo.cpp
)
add_library(pcmpc::framework ALIAS pcmpc_framework)
if(PCMPC_FUZZ)
  target_compile_options(pcmpc_framework PRIVATE -fsanitize=fuzzer-no-link ${PCMPC_FUZZ_COVERAGE_FLAGS})
  get_target_property(pcmpc_framework_sources pcmpc_framework SOURCES)
  set_source_files_properties(${pcmpc_framework_sources} PROPERTIES OBJECT_DEPENDS ${PCMPC_FUZZ_COVERAGE_IGNORELIST})
endif()
target_include_directories(pcmpc_framework PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include/pcmpc>)
target_link_libraries(pcmpc_framework
  PUBLIC Eigen3::Eigen spdlog::spdlog nlohmann_json::nlohmann_json Boost::headers
  PRIVATE pcmpc_glpk pcmpc_cdd Boost::filesystem SUNDIALS::cvodes ${CMAKE_DL_LIBS} Threads::Threads)
set_source_files_properties(plugin/registry.cpp PROPERTIES COMPILE_DEFINITIONS
  "PCMPC_BUILD_PLUGIN_DIR=\"${PCMPC_PLUGIN_OUTPUT_DIR}\";PCMPC_INSTALL_PLUGIN_DIR=\"${PCMPC_INSTALL_PLUGIN_DIR}\";PCMPC_BUILD_LIB_DIR=\"${CMAKE_CURRENT_BINARY_DIR}\"")
set_target_properties(pcmpc_framework PROPERTIES OUTPUT_NAME pcmpc EXPORT_NAME framework)

add_executable(pcmpc cli/main.cpp cli/terminal_progress.cpp)
target_link_libraries(pcmpc PRIVATE pcmpc_framework)
target_compile_definitions(pcmpc PRIVATE PCMPC_VERSION="${PROJECT_VERSION}" PCMPC_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot.py"
  PCMPC_INSTALLED_PLOT_SCRIPT="${CMAKE_INSTALL_FULL_DATADIR}/pcmpc/plot.py")
