# pmon::novelty — "none of these": a calibrated novelty score per event window from the
# recognisers' per-event log-scores, the `unknown` threshold for a stated false-alarm rate, and
# the ROC AUC used to measure it. Its own folder (not belief/): it judges one window against the
# training data and knows nothing of the contact network; the belief tracker uses the network and
# knows nothing of calibration data. See docs/standalone.md.
add_library(pmon_novelty STATIC src/novelty.cc src/monitor_novelty.cc src/no_change.cc
            src/novelty_gate.cc)
add_library(pmon::novelty ALIAS pmon_novelty)
target_include_directories(pmon_novelty PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_novelty PUBLIC absl::status absl::statusor pmon::framework PRIVATE pmon::flags)

if(PMON_BUILD_TESTS)
  pmon_add_test(novelty_test test/novelty_test.cc test/novelty_gate_test.cc LIBS pmon::novelty)
endif()
