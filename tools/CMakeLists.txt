# The `pmon` command line: one binary; each subcommand group is a file pmon/<group>_commands.cc
# that registers itself (pmon/commands.h), so a new group needs no edit here.
file(GLOB PMON_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pmon/*_commands.cc)
add_executable(pmon pmon/main.cc ${PMON_COMMAND_SOURCES})
target_link_libraries(pmon PRIVATE pmon::framework pmon::flags CLI11::CLI11
                      nlohmann_json::nlohmann_json)
# Command groups that need more than the framework: their libraries are linked when they exist
# (evaluated at generate time, so the order of add_subdirectory does not matter).
foreach(lib pmon_hmm_core pmon_sim pmon_logs pmon_eval pmon_uci pmon_dec pmon_report)
  target_link_libraries(pmon PRIVATE $<TARGET_NAME_IF_EXISTS:${lib}>)
endforeach()

# `pmon dataset triggers` on a tiny record-hold set (e1, e19; 2 examples each): every example
# carries its motion start, e1 triggers on every example, and e19 — whose commanded motion loads
# the contact first — triggers before its labelled onset (a negative median offset). A bad
# detector is a usage error naming the field.
if(PMON_BUILD_TESTS AND TARGET pmon_sim)
  set(_trig_data ${CMAKE_BINARY_DIR}/dataset_triggers_data)
  file(MAKE_DIRECTORY ${_trig_data})
  add_test(NAME dataset_triggers_data
    COMMAND pmon simulate --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
            --events e1,e19 --examples-per-event 2 --seed 5 --record-hold --quiet
            --out ${_trig_data}/held.pmds)
  set_tests_properties(dataset_triggers_data PROPERTIES FIXTURES_SETUP dataset_triggers_data)
  add_test(NAME dataset_triggers_json
    COMMAND pmon dataset triggers ${_trig_data}/held.pmds
            --detector "{\"delta_f\":20,\"holdoff_samples\":340}" --json)
  set_tests_properties(dataset_triggers_json PROPERTIES FIXTURES_REQUIRED dataset_triggers_data
    PASS_REGULAR_EXPRESSION
    "\"e1\":{[^}]*\"triggered\":2,\"with_motion_start\":2}.*\"e19\":{[^}]*\"offset_ms_p50\":-[0-9]")
  add_test(NAME dataset_triggers_bad_detector
    COMMAND pmon dataset triggers ${_trig_data}/held.pmds --detector "{\"delta_f\":-1}")
  set_tests_properties(dataset_triggers_bad_detector PROPERTIES
    FIXTURES_REQUIRED dataset_triggers_data
    PASS_REGULAR_EXPRESSION "--detector: detector.delta_f = -1")
endif()
