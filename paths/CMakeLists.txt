# pmon::paths — where a binary finds its task files, configs and plugins: relative to the binary
# (installed: <prefix>/share/pmon, <prefix>/lib/pmon/plugins), else the source and build tree,
# never the current folder (include/pmon/paths/paths.h).
add_library(pmon_paths STATIC src/paths.cc)
add_library(pmon::paths ALIAS pmon_paths)
target_include_directories(pmon_paths PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_paths PRIVATE pmon::flags)
target_compile_definitions(pmon_paths PRIVATE PMON_SOURCE_TREE="${PROJECT_SOURCE_DIR}")

if(PMON_BUILD_TESTS)
  pmon_add_test(paths_test test/paths_test.cc LIBS pmon::paths)
  target_compile_definitions(paths_test PRIVATE PMON_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
