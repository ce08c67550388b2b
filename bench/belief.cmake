# pmon::belief benchmark: the cost of one belief update (the forward filter over the L-shaped
# task's 11 states and 25 events) and of the novelty score. Target (issue 15): ≤ 5 µs per event.
# Run: build/bin/belief_bench
if(TARGET pmon_belief AND TARGET pmon_novelty)
  add_executable(belief_bench ${CMAKE_CURRENT_LIST_DIR}/belief_bench.cc)
  target_link_libraries(belief_bench PRIVATE pmon::belief pmon::novelty pmon::framework pmon::flags
                        benchmark::benchmark)
  target_compile_definitions(belief_bench PRIVATE PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
