# The Node.js client (package.json, @grpc/grpc-js + @grpc/proto-loader + protobufjs from the npm
# registry, pinned by package-lock.json). The fixture node_client_modules runs `npm ci` into the
# build tree; node_client_test runs node's test runner against a real pmon-monitor and the
# simulated dataset of clients/CMakeLists.txt. Both report "skipped" when node/npm are missing.
if(PMON_BUILD_TESTS AND TARGET pmon AND TARGET pmon_sim AND TARGET pmon-monitor)
  set(_runner ${CMAKE_CURRENT_SOURCE_DIR}/test/ctest.sh)
  set(_modules ${CMAKE_CURRENT_BINARY_DIR}/npm)
  add_test(NAME node_client_modules
    COMMAND sh ${_runner} install ${_modules} ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(node_client_modules PROPERTIES
    FIXTURES_SETUP node_modules SKIP_RETURN_CODE 77 TIMEOUT 300)
  add_test(NAME node_client_test
    COMMAND sh ${_runner} test ${_modules} ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(node_client_test PROPERTIES
    FIXTURES_REQUIRED "node_modules;clients_sim_dataset" SKIP_RETURN_CODE 77 TIMEOUT 180
    ENVIRONMENT "PMON_BIN=$<TARGET_FILE:pmon>;PMON_MONITOR=$<TARGET_FILE:pmon-monitor>;PMON_PLUGIN_DIR=${CMAKE_BINARY_DIR}/test_plugins;PMON_TASK=${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto;PMON_DATASET=${PMON_CLIENTS_SIM_DATASET}")
endif()
