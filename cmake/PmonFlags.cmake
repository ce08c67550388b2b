# One shared flags target that every pmon target links privately.
add_library(pmon_flags INTERFACE)
add_library(pmon::flags ALIAS pmon_flags)
target_compile_options(pmon_flags INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  target_compile_options(pmon_flags INTERFACE -O3 -march=x86-64-v2)
endif()

include(${CMAKE_CURRENT_LIST_DIR}/pmonPlugin.cmake)

# pmon_add_plugin(NAME SOURCES...): a monitor plugin as a MODULE library with hidden visibility,
# written to ${PMON_PLUGIN_OUTPUT_DIRECTORY} as lib<NAME>.so. The plugin exports only what
# PMON_EXPORT_MONITOR (framework/include/pmon/framework/plugin_export.h) marks.
function(pmon_add_plugin name)
  add_library(${name} MODULE ${ARGN})
  set_target_properties(${name} PROPERTIES
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${PMON_PLUGIN_OUTPUT_DIRECTORY})
  target_link_libraries(${name} PRIVATE pmon::sdk pmon::flags)
  pmon_plugin_link_options(${name})
endfunction()

# pmon_add_test(NAME SOURCES... [LIBS ...]): a GoogleTest binary registered with ctest, each of
# its tests labelled NAME (`ctest -L '^hmm_test$'` runs one binary's tests; scripts/test.sh
# --binaries selects by it).
function(pmon_add_test name)
  cmake_parse_arguments(T "" "" "LIBS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main pmon::flags ${T_LIBS})
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
    PROPERTIES LABELS ${name}
               ENVIRONMENT "PMON_PLUGIN_DIR=${PMON_PLUGIN_OUTPUT_DIRECTORY};PMON_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
    DISCOVERY_TIMEOUT 60)
endfunction()
