# pmon::logs — recorded F/T text logs and their labels in and out of pmon datasets
# (`pmon log import` / `pmon log export`, tools/pmon/log_commands.cc; docs/recorded-logs.md).
add_library(pmon_logs
  src/text_log.cc
  src/log_import.cc)
add_library(pmon::logs ALIAS pmon_logs)
target_include_directories(pmon_logs PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pmon_logs
  PUBLIC pmon::framework absl::status absl::statusor absl::strings
  PRIVATE pmon::flags)

if(PMON_BUILD_TESTS)
  pmon_add_test(logs_test test/text_log_test.cc test/log_import_test.cc LIBS pmon::logs)
endif()

# The command line end to end on the simulated cell: record-hold examples of five events whose
# contact change steps the force (e1 e2 e3 e6 e15; docs/recorded-logs.md says why others do
# not), exported as whitespace text in ms without a header, re-imported with the task, then
# `pmon detector calibrate` cross-validated by trial must find every labelled change within
# ±0.1 s without a false alarm. (tools/ is added after logs/: pmon by generator expression.)
if(PMON_BUILD_TESTS AND TARGET pmon_sim)
  set(_logs_cli ${CMAKE_BINARY_DIR}/logs_cli_data)
  file(MAKE_DIRECTORY ${_logs_cli})
  set(_task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto)
  add_test(NAME logs_cli_simulate
    COMMAND $<TARGET_FILE:pmon> simulate --task ${_task} --events e1,e2,e3,e6,e15
            --examples-per-event 4 --record-hold --seed 5 --quiet --out ${_logs_cli}/held.pmds)
  add_test(NAME logs_cli_export
    COMMAND $<TARGET_FILE:pmon> log export --data ${_logs_cli}/held.pmds --out ${_logs_cli}/text
            --delimiter space --no-header --time-unit ms)
  add_test(NAME logs_cli_import
    COMMAND $<TARGET_FILE:pmon> log import --manifest ${_logs_cli}/text/manifest.csv
            --columns t,fx,fy,fz,tx,ty,tz,x,y,theta,vx,vy,wz --time-unit ms --window-before 3
            --task ${_task} --out ${_logs_cli}/reimported.pmds)
  set_tests_properties(logs_cli_simulate PROPERTIES FIXTURES_SETUP logs_cli_sim)
  set_tests_properties(logs_cli_export PROPERTIES FIXTURES_REQUIRED logs_cli_sim
                       FIXTURES_SETUP logs_cli_text)
  set_tests_properties(logs_cli_import PROPERTIES FIXTURES_REQUIRED logs_cli_text
                       FIXTURES_SETUP logs_cli_reimported
                       PASS_REGULAR_EXPRESSION "20 trials, [0-9]+ samples at 500.000 Hz, 20 event examples")
  add_test(NAME logs_cli_calibrate_finds_the_events
    COMMAND $<TARGET_FILE:pmon> detector calibrate --data ${_logs_cli}/reimported.pmds --folds 4
            --json --out ${_logs_cli}/detector.json)
  set_tests_properties(logs_cli_calibrate_finds_the_events PROPERTIES
    FIXTURES_REQUIRED logs_cli_reimported FIXTURES_SETUP logs_cli_detector
    PASS_REGULAR_EXPRESSION "\"f1\":1\\.0,\"false_alarms\":0,.*\"hits\":20,\"in_sample\".*\"labelled\":20,\"lag_s\""
    FAIL_REGULAR_EXPRESSION "pmon detector calibrate:")
  # The written detector, scored on the native dataset (the same trials before the text round
  # trip): every change hit, no false alarm.
  add_test(NAME logs_cli_score_native
    COMMAND $<TARGET_FILE:pmon> detector score --data ${_logs_cli}/held.pmds
            --detector ${_logs_cli}/detector.json --json)
  set_tests_properties(logs_cli_score_native PROPERTIES FIXTURES_REQUIRED logs_cli_detector
    PASS_REGULAR_EXPRESSION "\"f1\":1\\.0,\"false_alarms\":0,.*\"hits\":20,\"labelled\":20,"
    FAIL_REGULAR_EXPRESSION "pmon detector score:")
  # A bad log is a usage error naming file, line and column.
  file(WRITE ${_logs_cli}/bad/bad.txt "0 1 2 3 4 5 6\n0.005 1 2 x 4 5 6\n")
  file(WRITE ${_logs_cli}/bad/manifest.csv "trial,log,labels\nA,bad.txt,\n")
  add_test(NAME logs_cli_import_bad_number
    COMMAND $<TARGET_FILE:pmon> log import --manifest ${_logs_cli}/bad/manifest.csv
            --columns t,fx,fy,fz,tx,ty,tz --out ${_logs_cli}/bad/out.pmds)
  set_tests_properties(logs_cli_import_bad_number PROPERTIES
    PASS_REGULAR_EXPRESSION "bad.txt:2:4 \\(fz\\): 'x' is not a number")
endif()
