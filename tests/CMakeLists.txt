# End-to-end tests: the whole cell (pmon demo → pmon-scorbot, pmon-monitor, pmon-dec as separate
# processes on 127.0.0.1). Built when the demo's parts exist; on by default (CI runs it).
option(PMON_E2E_TESTS "Register the end-to-end demo test" ON)
if(PMON_E2E_TESTS AND TARGET pmon-dec AND TARGET pmon-scorbot AND TARGET pmon-monitor
   AND TARGET pmon_hmm AND TARGET pmon_sim)
  pmon_add_test(demo_e2e_test demo_e2e_test.cc LIBS nlohmann_json::nlohmann_json)
  target_compile_definitions(demo_e2e_test PRIVATE PMON_CLI="$<TARGET_FILE:pmon>")
  add_dependencies(demo_e2e_test pmon pmon-dec pmon-scorbot pmon-monitor pmon_hmm)
endif()

# The servers as processes with TLS, tokens and the listen rule (docs/security.md).
if(TARGET pmon-dec AND TARGET pmon-scorbot AND TARGET pmon-monitor AND TARGET pmon_hmm
   AND TARGET pmon_sim AND TARGET pmon::demo)
  pmon_add_test(security_process_test security_process_test.cc
    LIBS pmon::demo pmon::throwaway_ca pmon::framework pmon::grpc_monitor pmon::grpc_scorbot)
  target_include_directories(security_process_test PRIVATE ${CMAKE_SOURCE_DIR}/services/monitor/test)
  target_compile_definitions(security_process_test PRIVATE
    PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    PMON_PLUGIN_OUTPUT_DIR="${PMON_PLUGIN_OUTPUT_DIRECTORY}"
    PMON_MONITOR_BINARY="$<TARGET_FILE:pmon-monitor>"
    PMON_SCORBOT_BINARY="$<TARGET_FILE:pmon-scorbot>"
    PMON_DEC_BINARY="$<TARGET_FILE:pmon-dec>")
  add_dependencies(security_process_test pmon-dec pmon-scorbot pmon-monitor pmon_hmm)
endif()

# docs/bad-input.md against the tests it names (scripts/check_bad_input.py).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND AND PMON_BUILD_TESTS)
  add_test(NAME bad_input_table
           COMMAND Python3::Interpreter ${CMAKE_SOURCE_DIR}/scripts/check_bad_input.py
                   ${CMAKE_SOURCE_DIR})
endif()
