# The framework's layers, lowest first (docs/architecture.md, "Layers"). Each layer is a target of
# its own and sees only its own headers and those of the layers below it: its include directory is
# a view (build/framework/layers/<layer>) holding links to exactly those folders, so a layer that
# includes a higher one fails to compile ("No such file or directory"). The layers below `json` in
# the dependency order that must not see nlohmann::json get a stand-in <nlohmann/json.hpp> that
# stops the build. The shared library libpcmpc is all layers' objects.
set(PCMPC_LAYERS util json plugin control sets model solver tube hierarchy design sim io config campaign autodesign)
set(PCMPC_JSON_FREE_LAYERS util control sets model solver tube hierarchy design sim)

set(pcmpc_util_SOURCES util/error.cpp util/progress.cpp util/shape.cpp util/sha256.cpp)
set(pcmpc_json_SOURCES json/json.cpp)
set(pcmpc_plugin_SOURCES plugin/registry.cpp)
set(pcmpc_control_SOURCES control/lqr.cpp control/condensing.cpp)
set(pcmpc_sets_SOURCES sets/lp.cpp sets/polytope.cpp sets/mrpi.cpp sets/invariant.cpp sets/controllable.cpp sets/zonotope.cpp
    sets/template_rpi.cpp)
set(pcmpc_model_SOURCES model/model.cpp model/checked_model.cpp model/continuous.cpp)
set(pcmpc_solver_SOURCES solver/qp.cpp solver/ocp_qp.cpp)
set(pcmpc_tube_SOURCES tube/certificate.cpp tube/model_error.cpp)
set(pcmpc_hierarchy_SOURCES hierarchy/level.cpp hierarchy/stack.cpp)
set(pcmpc_design_SOURCES design/designer.cpp)
set(pcmpc_io_SOURCES io/report_json.cpp io/run_json.cpp io/files.cpp)
set(pcmpc_config_SOURCES config/hierarchy.cpp)
set(pcmpc_sim_SOURCES sim/closed_loop.cpp sim/disturbance.cpp)
set(pcmpc_campaign_SOURCES campaign/montecarlo.cpp)
set(pcmpc_autodesign_SOURCES autodesign/autodesign.cpp)

# third-party headers and libraries per layer (Eigen everywhere)
set(pcmpc_sets_DEPS pcmpc_glpk pcmpc_cdd)
set(pcmpc_plugin_DEPS Boost::headers Boost::filesystem)
set(pcmpc_model_DEPS SUNDIALS::cvodes)
set(pcmpc_campaign_DEPS pcmpc_glpk)

set(poison ${CMAKE_CURRENT_BINARY_DIR}/layers/no-json)
file(MAKE_DIRECTORY ${poison}/nlohmann)
foreach(h json.hpp json_fwd.hpp)
  file(WRITE ${poison}/nlohmann/${h}
       "#error \"this layer of pcmpc must not use nlohmann::json (framework/CMakeLists.txt, PCMPC_JSON_FREE_LAYERS)\"\n")
endforeach()

set(below "")
set(pcmpc_layer_objects "")
foreach(layer ${PCMPC_LAYERS})
  set(view ${CMAKE_CURRENT_BINARY_DIR}/layers/${layer})
  file(REMOVE_RECURSE ${view})
  file(MAKE_DIRECTORY ${view})
  foreach(folder ${below} ${layer})
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${folder} ${view}/${folder} SYMBOLIC)
  endforeach()
  add_library(pcmpc_${layer} OBJECT ${pcmpc_${layer}_SOURCES})
  set_target_properties(pcmpc_${layer} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(layer IN_LIST PCMPC_JSON_FREE_LAYERS)
    target_include_directories(pcmpc_${layer} BEFORE PRIVATE ${poison})
  endif()
  target_include_directories(pcmpc_${layer} PRIVATE ${view})
  target_link_libraries(pcmpc_${layer} PRIVATE Eigen3::Eigen spdlog::spdlog ${pcmpc_${layer}_DEPS})
  if(PCMPC_FUZZ)
    target_compile_options(pcmpc_${layer} PRIVATE -fsanitize=fuzzer-no-link ${PCMPC_FUZZ_COVERAGE_FLAGS})
    set_source_files_properties(${pcmpc_${layer}_SOURCES} PROPERTIES OBJECT_DEPENDS ${PCMPC_FUZZ_COVERAGE_IGNORELIST})
  endif()
  list(APPEND pcmpc_layer_objects $<TARGET_OBJECTS:pcmpc_${layer}>)
  list(APPEND below ${layer})
endforeach()

# The public SDK (installed; docs/api.md): plugin authors' and embedding users' headers and every
# header they include. Internal (not installed): cli/, io/, control/condensing, model/checked_model,
# tube/model_error, util/progress.
set(PCMPC_SDK_HEADERS
  util/error.hpp util/shape.hpp json/json.hpp
  plugin/family.hpp plugin/plugin_api.hpp plugin/options.hpp plugin/box_option.hpp plugin/registry.hpp
  control/lqr.hpp
  sets/polytope.hpp sets/lp.hpp sets/mrpi.hpp sets/invariant.hpp sets/controllable.hpp sets/zonotope.hpp sets/template_rpi.hpp
  model/model.hpp model/autodiff_model.hpp model/continuous.hpp
  solver/qp.hpp solver/nlp.hpp solver/ocp_qp.hpp
  tube/tube_designer.hpp tube/certificate.hpp tube/guarantee.hpp tube/options.hpp
  hierarchy/controller.hpp hierarchy/level.hpp hierarchy/stack.hpp
  design/choices.hpp design/report.hpp design/designer.hpp
  config/hierarchy.hpp
  sim/disturbance.hpp sim/summary.hpp sim/closed_loop.hpp
  campaign/montecarlo.hpp autodesign/autodesign.hpp
  PARENT_SCOPE)

add_library(pcmpc_framework SHARED ${pcmpc_layer_objects})
add_library(pcmpc::framework ALIAS pcmpc_framework)
target_include_directories(pcmpc_framework PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include/pcmpc>)
target_link_libraries(pcmpc_framework
  PUBLIC Eigen3::Eigen spdlog::spdlog nlohmann_json::nlohmann_json Boost::headers
  PRIVATE pcmpc_glpk pcmpc_cdd Boost::filesystem SUNDIALS::cvodes ${CMAKE_DL_LIBS} Threads::Threads)
set_source_files_properties(plugin/registry.cpp PROPERTIES COMPILE_DEFINITIONS
  "PCMPC_BUILD_PLUGIN_DIR=\"${PCMPC_PLUGIN_OUTPUT_DIR}\";PCMPC_INSTALL_PLUGIN_DIR=\"${PCMPC_INSTALL_PLUGIN_DIR}\";PCMPC_BUILD_LIB_DIR=\"${CMAKE_CURRENT_BINARY_DIR}\"")
set_target_properties(pcmpc_framework PROPERTIES OUTPUT_NAME pcmpc EXPORT_NAME framework)

add_executable(pcmpc cli/main.cpp cli/args.cpp cli/common.cpp cli/table.cpp cli/terminal_progress.cpp cli/run.cpp cli/validate.cpp cli/sets.cpp
  cli/bench.cpp cli/horizon.cpp cli/design.cpp cli/check_model.cpp cli/montecarlo.cpp cli/merge.cpp cli/plugins.cpp cli/plot.cpp cli/help.cpp)
target_link_libraries(pcmpc PRIVATE pcmpc_framework)
target_compile_definitions(pcmpc PRIVATE PCMPC_VERSION="${PROJECT_VERSION}" PCMPC_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot.py"
  PCMPC_INSTALLED_PLOT_SCRIPT="${CMAKE_INSTALL_FULL_DATADIR}/pcmpc/plot.py")
