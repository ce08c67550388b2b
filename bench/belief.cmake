# pmon::belief benchmark: the cost of one belief update (the forward filter over the L-shaped
# task's 11 states and 25 events) and of the novelty score. Target (issue 15): ≤ 5 µs per event.
# Run: build/bin/belief_bench
if(TARGET pmon_belief AND TARGET pmon_novelty)
  add_executable(belief_bench ${CMAKE_CURRENT_LIST_DIR}/belief_bench.cc)
  target_link_libraries(belief_bench PRIVATE pmon::belief pmon::novelty pmon::framework pmon::flags
                        benchmark::benchmark)
  target_compile_definitions(belief_bench PRIVATE PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# novelty_measure: novelty ROC AUC on left-out events and on each physical fault kind with the HMM
# plugin, threshold chosen on a calibration set (docs/standalone.md has the commands).
if(TARGET pmon_novelty AND TARGET pmon_eval AND TARGET pmon_hmm)
  add_executable(novelty_measure ${CMAKE_CURRENT_LIST_DIR}/novelty_measure.cc)
  target_link_libraries(novelty_measure PRIVATE pmon::novelty pmon::eval pmon::framework
                        pmon::report pmon::flags)
  add_dependencies(novelty_measure pmon_hmm)
  foreach(p pmon_energy pmon_qualitative)
    if(TARGET ${p})
      add_dependencies(novelty_measure ${p})
    endif()
  endforeach()
endif()
