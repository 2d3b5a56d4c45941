include(GoogleTest)
set(PCMPC_TEST_ENV "")
set(PCMPC_TEST_CXX_FLAGS "")
if(PCMPC_SANITIZE)
  set(PCMPC_TEST_ENV "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
  set(PCMPC_TEST_CXX_FLAGS "-fsanitize=address,undefined -fno-omit-frame-pointer")  # plugins must share the host's flags
endif()
set(PCMPC_FAULT_PLUGIN_DIR ${CMAKE_BINARY_DIR}/test-plugins-faults)
set(PCMPC_UNTRUSTED_PLUGIN_DIR ${CMAKE_BINARY_DIR}/test-plugins-untrusted)
configure_file(test_config.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/test_config.hpp.pre @ONLY)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/test_config.hpp INPUT ${CMAKE_CURRENT_BINARY_DIR}/test_config.hpp.pre)
# a model plugin with injectable faults, in its own folder (tests name it in "plugin_paths")
add_library(pcmpc-model-faulty MODULE plugins/faulty_model.cpp)
target_link_libraries(pcmpc-model-faulty PRIVATE pcmpc_framework)
set_target_properties(pcmpc-model-faulty PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                      LIBRARY_OUTPUT_DIRECTORY ${PCMPC_FAULT_PLUGIN_DIR})

# not a plugin, named as the installed model plugin double-integrator, whose static initialiser
# writes a marker file: a hierarchy file's plugin_paths naming its folder must not load it unless allowed
add_library(pcmpc-test-not-a-plugin MODULE plugins/not_a_plugin.cpp)
set_target_properties(pcmpc-test-not-a-plugin PROPERTIES PREFIX "" OUTPUT_NAME pcmpc-model-double-integrator
                      LIBRARY_OUTPUT_DIRECTORY ${PCMPC_UNTRUSTED_PLUGIN_DIR})

function(pcmpc_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE pcmpc_framework GTest::gtest_main ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
  add_dependencies(${name} pcmpc-runtime pcmpc-model-faulty pcmpc-test-not-a-plugin pcmpc-embed-example)  # the command, every plugin, the test plugins, the embedding example
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ENVIRONMENT "${PCMPC_TEST_ENV}")
endfunction()

pcmpc_test(test_lqr)
pcmpc_test(test_polytope pcmpc_cdd)
pcmpc_test(test_mrpi)
pcmpc_test(test_invariant)
pcmpc_test(test_controllable)
pcmpc_test(test_json_schema)
pcmpc_test(test_qp_solvers)
pcmpc_test(test_hot_start pcmpc_goldfarb_idnani)
pcmpc_test(test_sparse_ipm)
pcmpc_test(test_plugin_registry)
pcmpc_test(test_plugin_safety)
pcmpc_test(test_plugin_options)
pcmpc_test(test_models)
pcmpc_test(test_model_error)
pcmpc_test(test_config_errors)
pcmpc_test(test_model_options)
pcmpc_test(test_level)
pcmpc_test(test_design)
pcmpc_test(test_reach)
pcmpc_test(test_async_parent)
pcmpc_test(test_theorem1_count)
if(NOT PCMPC_SANITIZE)  # it replaces malloc, which the sanitizers own
  pcmpc_test(test_allocations)
  target_link_libraries(test_allocations PRIVATE dl)
endif()
pcmpc_test(test_examples_e2e)
pcmpc_test(test_cli)
pcmpc_test(test_continuous)
pcmpc_test(test_sqp)
pcmpc_test(test_faults)
pcmpc_test(test_zonotope)
pcmpc_test(test_template_rpi)
pcmpc_test(test_montecarlo)
pcmpc_test(test_closed_loop)
pcmpc_test(test_run_json)
pcmpc_test(test_autodesign)
pcmpc_test(test_design_e2e)
# the independent formulation of paper eqs. (Parent)/(Child) is solved with Ipopt directly
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
pcmpc_test(test_formulation PkgConfig::IPOPT)
# The Python module's pytest suite (python/tests), with Debian's interpreter and the build tree's package.
if(PCMPC_PYTHON)
  add_test(NAME Python.Pytest COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(Python.Pytest PROPERTIES TIMEOUT 900 ENVIRONMENT
    "PYTHONPATH=${PCMPC_PYTHON_DIR};PCMPC_SOURCE_DIR=${PROJECT_SOURCE_DIR};PCMPC_CLI=$<TARGET_FILE:pcmpc>")
endif()

add_test(NAME OutOfTree.PluginBuiltAgainstTheInstalledPackage
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} "${PCMPC_TEST_CXX_FLAGS}" ${CMAKE_CXX_COMPILER})
set_tests_properties(OutOfTree.PluginBuiltAgainstTheInstalledPackage PROPERTIES TIMEOUT 600 ENVIRONMENT "${PCMPC_TEST_ENV}")
# a 4-slice campaign as a Slurm job array on a local single-node Slurm (scripts/local-slurm.sh),
# merged by a dependent job, equals the unsplit campaign; skipped (77) without slurm-wlm and munge
add_test(NAME Slurm.FourSliceJobArrayEqualsUnsplitCampaign
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_campaign.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:pcmpc>)
set_tests_properties(Slurm.FourSliceJobArrayEqualsUnsplitCampaign PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 LABELS slurm
                     ENVIRONMENT "${PCMPC_TEST_ENV}")

# libFuzzer targets (clang, -DPCMPC_FUZZ=ON): fuzz_validate, the checks without the sets
# (config::checkHierarchy, fast); fuzz_config, the whole loader with its sets (slow).
if(PCMPC_FUZZ)
  get_property(PCMPC_FUZZ_PLUGINS GLOBAL PROPERTY PCMPC_PLUGIN_TARGETS)  # every plugin an input may name
  foreach(target fuzz_validate fuzz_config)
    add_executable(${target} fuzz/${target}.cpp)
    target_link_libraries(${target} PRIVATE pcmpc_framework)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    add_dependencies(${target} ${PCMPC_FUZZ_PLUGINS})
  endforeach()
endif()

# The layers (framework/CMakeLists.txt): an upward include and nlohmann::json below the json line
# fail to compile, with the messages that say why; the same view compiles the layer's own headers.
get_target_property(pcmpc_eigen_includes Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
set(pcmpc_hierarchy_view -std=c++17 -fsyntax-only -I${PROJECT_BINARY_DIR}/framework/layers/no-json
    -I${PROJECT_BINARY_DIR}/framework/layers/hierarchy -I${pcmpc_eigen_includes})
add_test(NAME Layers.HierarchyCompilesInItsView
         COMMAND ${CMAKE_CXX_COMPILER} ${pcmpc_hierarchy_view} ${CMAKE_CURRENT_SOURCE_DIR}/layers/hierarchy_ok.cpp)
add_test(NAME Layers.AnUpwardIncludeFailsToCompile
         COMMAND ${CMAKE_CXX_COMPILER} ${pcmpc_hierarchy_view} ${CMAKE_CURRENT_SOURCE_DIR}/layers/upward_include.cpp)
set_tests_properties(Layers.AnUpwardIncludeFailsToCompile PROPERTIES PASS_REGULAR_EXPRESSION "config/hierarchy.hpp: No such file or directory;'config/hierarchy.hpp' file not found")
add_test(NAME Layers.NlohmannJsonIsRefusedInHierarchy
         COMMAND ${CMAKE_CXX_COMPILER} ${pcmpc_hierarchy_view} ${CMAKE_CURRENT_SOURCE_DIR}/layers/json_in_hierarchy.cpp)
set_tests_properties(Layers.NlohmannJsonIsRefusedInHierarchy PROPERTIES PASS_REGULAR_EXPRESSION "must not use nlohmann::json")
