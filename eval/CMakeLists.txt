# pmon::eval — cross-validation, metrics, the naive Bayes baseline and the UCI Robot Execution
# Failures importer (docs/uci.md). The `pmon eval` and `pmon dataset import-uci` commands are in
# tools/pmon/eval_commands.cc.
add_library(pmon_eval
  src/cross_validation.cc
  src/detector_calibration.cc
  src/augment.cc
  src/baselines.cc
  src/evaluator.cc
  src/grouped_folds.cc
  src/lambda_choice.cc
  src/metrics.cc
  src/naive_bayes.cc
  src/recorded_eval.cc
  src/sha256.cc
  src/sim_eval.cc
  src/sim_eval_novelty.cc
  src/sim_eval_pictures.cc
  src/sim_eval_report.cc
  src/sim_eval_standalone.cc
  src/sim_eval_standalone_report.cc
  src/sim_eval_standalone_picture.cc
  src/standardiser.cc
  src/uci.cc)
add_library(pmon::eval ALIAS pmon_eval)
target_include_directories(pmon_eval PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pmon_eval
  PUBLIC pmon::framework absl::status absl::statusor
  PRIVATE pmon::flags pmon::belief pmon::novelty pmon::sim pmon::geometry pmon::logs nlohmann_json::nlohmann_json pmon::report PkgConfig::NETTLE)

if(PMON_BUILD_TESTS)
  add_subdirectory(test)
endif()

# The simulated-data evaluation (sim_eval.h, docs/eval.md): tiny e4/e5 sets (4 examples per event,
# three seeds) written by `pmon simulate` (a ctest fixture), evaluated in eval_sim_test through the
# real HMM plugin (and the other monitors when they are built) and by `pmon eval --json`.
if(PMON_BUILD_TESTS AND TARGET pmon_sim AND TARGET pmon_hmm)
  set(_sim_eval_data ${CMAKE_BINARY_DIR}/sim_eval_data)
  file(MAKE_DIRECTORY ${_sim_eval_data})
  foreach(seed 101 202 303)
    add_test(NAME eval_sim_data_${seed}
      COMMAND $<TARGET_FILE:pmon> simulate --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
              --events e4,e5 --examples-per-event 4 --seed ${seed} --quiet
              --out ${_sim_eval_data}/s${seed}.pmds)
    set_tests_properties(eval_sim_data_${seed} PROPERTIES FIXTURES_SETUP sim_eval_data)
  endforeach()
  # Not pmon_add_test: its discovered tests cannot carry the fixture.
  add_executable(eval_sim_test test/sim_eval_test.cc)
  target_link_libraries(eval_sim_test PRIVATE GTest::gtest GTest::gtest_main pmon::flags
                        pmon::eval pmon::framework nlohmann_json::nlohmann_json)
  target_compile_definitions(eval_sim_test PRIVATE PMON_SIM_EVAL_DATA="${_sim_eval_data}")
  add_test(NAME eval_sim_test COMMAND eval_sim_test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(eval_sim_test PROPERTIES FIXTURES_REQUIRED sim_eval_data
    ENVIRONMENT "PMON_PLUGIN_DIR=${PMON_PLUGIN_OUTPUT_DIRECTORY};PMON_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  add_dependencies(eval_sim_test pmon_hmm)
  foreach(p pmon_qualitative pmon_energy)
    if(TARGET ${p})
      add_dependencies(eval_sim_test ${p})
    endif()
  endforeach()
  # `pmon eval --json` on the three sets above (s101 trains, s202 calibrates, s303 tests), the
  # shipped default config and plugins, with EXTRA arguments: passes when the output matches PASS
  # and pmon eval reports no error.
  function(pmon_eval_cli_test name pass)
    add_test(NAME ${name}
      COMMAND $<TARGET_FILE:pmon> eval --train ${_sim_eval_data}/s101.pmds
              --calibration ${_sim_eval_data}/s202.pmds --test ${_sim_eval_data}/s303.pmds
              ${ARGN}
              --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
              --config ${CMAKE_SOURCE_DIR}/eval/configs/sim_default.json
              --plugin-dir ${CMAKE_BINARY_DIR}/plugins --json --quiet)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED sim_eval_data
      PASS_REGULAR_EXPRESSION "${pass}" FAIL_REGULAR_EXPRESSION "pmon eval:")
  endfunction()
  pmon_eval_cli_test(eval_cli_sim_json
    "monitors....hmm....accuracy..[01]"
    --standalone-trials 0)
  # The monitor on its own (docs/standalone.md): novelty (a fault set: s303 stands in, only the
  # keys are checked here) and one whole trial streamed with no state updates.
  pmon_eval_cli_test(eval_cli_sim_standalone_json
    "\"auc_left_out_event\":[0-9.e-]+.*\"auc_faults\":{\"jam\":[0-9.e-]+.*\"standalone\":{\"ran\":true,\"accuracy\":[0-9.e-]+"
    --fault jam=${_sim_eval_data}/s303.pmds --standalone-trials 1 --standalone-chain-training 0)
  # Chained trials added to the standalone monitors' training (--standalone-chain-training): the
  # events of one chained trial each of the training and calibration seeds are cut into examples
  # (the trajectory's seven, all named in these sets' headers).
  pmon_eval_cli_test(eval_cli_sim_standalone_chain_json
    "\"standalone\":{\"ran\":true.*\"chain_training\":{\"trials\":1,\"train_examples\":7,\"calibration_examples\":7}"
    --standalone-trials 1 --standalone-chain-training 1)
  # #16's contract: --robust-test keeps robustness.monitors.<name>.accuracy and
  # robustness.fusion.<policy>.accuracy, adds the baselines, and the shipped default chooses λ.
  pmon_eval_cli_test(eval_cli_sim_robust_json
    "\"robustness\":{\"test\":[^}]*\"monitors\":{\"hmm\":{\"accuracy\":[01].*\"fusion\":{\"product\":{\"accuracy\":[01].*\"baselines\":{\"majority\":{\"accuracy\":[01].*\"lambda_choice\":{\"lambda_us\":[0-9]"
    --robust-test ${_sim_eval_data}/s101.pmds --standalone-trials 0)
endif()

# `pmon detector calibrate` on the simulator's own events: whole record-hold trials of all 25
# events (4 each, seed 7), a threshold per source state searched, 4 folds by trial. Measured
# 42 / 100 hits within ±0.1 s at 2.7 false alarms per minute (one threshold: 21 / 100 at 0.7);
# the floor is 30 %, at most 4 per minute (docs/recorded-logs.md §3 says why not 95 %).
if(PMON_BUILD_TESTS AND TARGET pmon_sim)
  set(_det_sim ${CMAKE_BINARY_DIR}/detector_sim_data)
  file(MAKE_DIRECTORY ${_det_sim})
  add_test(NAME detector_sim_data
    COMMAND $<TARGET_FILE:pmon> simulate --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
            --examples-per-event 4 --seed 7 --record-hold --quiet --out ${_det_sim}/held7.pmds)
  set_tests_properties(detector_sim_data PROPERTIES FIXTURES_SETUP detector_sim)
  add_test(NAME detector_calibrate_finds_the_simulators_events
    COMMAND ${CMAKE_COMMAND} -DPMON=$<TARGET_FILE:pmon>
            "-DARGS=detector;calibrate;--data;${_det_sim}/held7.pmds;--folds;4;--threshold-per-state;--motion-blank-s;0,0.1;--holdoff-s;0.75;--json"
            -DMIN_HIT_RATE=0.30 -DMAX_FA_PER_MIN=4 -P ${CMAKE_CURRENT_SOURCE_DIR}/test/detector_floor.cmake)
  set_tests_properties(detector_calibrate_finds_the_simulators_events PROPERTIES
    FIXTURES_REQUIRED detector_sim)
endif()
