# pmon::belief — a probability over a task's contact states, kept by a forward filter over the
# contact network at every detected event (false alarms and missed events included). Links the
# framework's task model only. See docs/standalone.md.
add_library(pmon_belief STATIC src/belief_tracker.cc src/window_belief.cc)
add_library(pmon::belief ALIAS pmon_belief)
target_include_directories(pmon_belief PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_belief PUBLIC pmon::framework pmon::novelty PRIVATE pmon::flags)

if(PMON_BUILD_TESTS)
  pmon_add_test(belief_test test/belief_tracker_test.cc LIBS pmon::belief)
  target_compile_definitions(belief_test PRIVATE PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # The allocation counter of the driver's hot-path tests (one home; it replaces operator new).
  pmon_add_test(window_belief_test test/window_belief_test.cc
    ${CMAKE_SOURCE_DIR}/services/scorbot/test/alloc_counter.cc LIBS pmon::belief)
  target_include_directories(window_belief_test PRIVATE ${CMAKE_SOURCE_DIR}/services/scorbot/test)
endif()
