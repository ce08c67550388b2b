# features_bench: the hot path (one window's features + the HMM scoring all 25 event models through
# the loaded plugin) for the shipped feature stages (eval/configs): the paper's, the previous
# default and the validated default of #16. Budget: features + 25 models <= 50 us.
#   build/bin/features_bench --benchmark_min_time=1
if(TARGET pmon_hmm)
  add_executable(features_bench ${CMAKE_CURRENT_LIST_DIR}/features_bench.cc)
  target_link_libraries(features_bench PRIVATE pmon::framework pmon::flags benchmark::benchmark)
  target_compile_definitions(features_bench PRIVATE
    PMON_HMM_PLUGIN_DIR="${PMON_PLUGIN_OUTPUT_DIRECTORY}"
    PMON_SOURCE_DIR="${CMAKE_CURRENT_LIST_DIR}/..")
  add_dependencies(features_bench pmon_hmm)
endif()
