# The client side of grpc.health.v1, for the tests only (reflection's messages come with
# gRPC::grpc++_reflection, which the server links).
set(PMON_MONITOR_TEST_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/protos)
set(gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen})
set(test_proto_srcs)
foreach(p grpc/health/v1/health)
  set(outs ${gen}/${p}.pb.cc ${gen}/${p}.pb.h ${gen}/${p}.grpc.pb.cc ${gen}/${p}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc --proto_path=${PMON_MONITOR_TEST_PROTO_DIR} --cpp_out=${gen}
            --grpc_out=${gen} --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
            ${PMON_MONITOR_TEST_PROTO_DIR}/${p}.proto
    DEPENDS ${PMON_MONITOR_TEST_PROTO_DIR}/${p}.proto
    COMMENT "protoc ${p}.proto (test client)")
  list(APPEND test_proto_srcs ${gen}/${p}.pb.cc ${gen}/${p}.grpc.pb.cc)
endforeach()
add_library(pmon_monitor_test_protos STATIC ${test_proto_srcs})
target_include_directories(pmon_monitor_test_protos PUBLIC ${gen})
target_link_libraries(pmon_monitor_test_protos PUBLIC gRPC::grpc++ protobuf::libprotobuf)

pmon_add_test(monitor_server_test monitor_server_test.cc
  LIBS pmon::monitor_server pmon_monitor_test_protos)
target_compile_definitions(monitor_server_test PRIVATE
  PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(monitor_server_test pmon_test_centroid)

# Fair scheduling: batches in slices give the verdicts of the batch run whole (the same fixture).
pmon_add_test(monitor_slice_test monitor_slice_test.cc
  LIBS pmon::monitor_server pmon_monitor_test_protos)
target_include_directories(monitor_slice_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../src)
target_compile_definitions(monitor_slice_test PRIVATE
  PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(monitor_slice_test pmon_test_centroid)

# Calibrate, the edge checks and the pmon-monitor process (the same fixture).
pmon_add_test(monitor_edge_test monitor_edge_test.cc
  LIBS pmon::monitor_server pmon_monitor_test_protos)
target_compile_definitions(monitor_edge_test PRIVATE
  PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  PMON_MONITOR_BINARY="$<TARGET_FILE:pmon-monitor>")
add_dependencies(monitor_edge_test pmon_test_centroid pmon-monitor)
# A plain pmon-monitor loads the default configuration's plugins from <build>/plugins.
if(TARGET pmon_hmm AND TARGET pmon_qualitative AND TARGET pmon_energy)
  target_compile_definitions(monitor_edge_test PRIVATE PMON_REAL_PLUGINS=1)
  add_dependencies(monitor_edge_test pmon_hmm pmon_qualitative pmon_energy)
endif()

# Metrics, the status page (in headless Chromium when installed) and JSON logs of the process.
pmon_add_test(monitor_observe_test monitor_observe_test.cc
  LIBS pmon::monitor_server pmon_monitor_test_protos nlohmann_json::nlohmann_json)
target_include_directories(monitor_observe_test PRIVATE ${CMAKE_SOURCE_DIR}/services/common/test)
target_compile_definitions(monitor_observe_test PRIVATE
  PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  PMON_BINARY_DIR="${CMAKE_BINARY_DIR}"
  PMON_MONITOR_BINARY="$<TARGET_FILE:pmon-monitor>"
  PMON_SCORBOT_BINARY="$<TARGET_FILE:pmon-scorbot>"
  PMON_DEC_BINARY="$<TARGET_FILE:pmon-dec>")
target_link_libraries(monitor_observe_test PRIVATE pmon::grpc_scorbot)
add_dependencies(monitor_observe_test pmon_test_centroid pmon-monitor pmon-scorbot pmon-dec)

# The SDK: install, build examples/monitor_plugin out of tree, load it in a server. One test,
# about 20 s (most of it compiling the example).
add_executable(sdk_example_test sdk_example_test.cc)
target_link_libraries(sdk_example_test PRIVATE pmon::monitor_server pmon::flags GTest::gtest
                      GTest::gtest_main)
target_compile_definitions(sdk_example_test PRIVATE
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  PMON_BINARY_DIR="${CMAKE_BINARY_DIR}"
  PMON_CMAKE_COMMAND="${CMAKE_COMMAND}"
  PMON_CMAKE_GENERATOR="${CMAKE_GENERATOR}")
add_dependencies(sdk_example_test pmon_framework pmon_proto)
add_test(NAME sdk_example_test COMMAND sdk_example_test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(sdk_example_test PROPERTIES TIMEOUT 120)

# With the real hmm plugin, when it is part of the build.
if(TARGET pmon_hmm)
  pmon_add_test(monitor_hmm_test monitor_hmm_test.cc LIBS pmon::monitor_server)
  target_compile_definitions(monitor_hmm_test PRIVATE
    PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    PMON_PLUGIN_OUTPUT_DIR="${PMON_PLUGIN_OUTPUT_DIRECTORY}")
  add_dependencies(monitor_hmm_test pmon_hmm)
endif()

# Calibrated fusion with the three real plugins, on the tiny simulated sets of the eval's
# `sim_eval_data` fixture (eval/CMakeLists.txt: e4/e5, 4 examples per event, seeds 101/202/303).
# Not pmon_add_test: its discovered tests cannot carry the fixture.
if(TARGET pmon_hmm AND TARGET pmon_qualitative AND TARGET pmon_energy AND TARGET pmon_sim)
  # monitor_early_test: early verdicts (provisional, then final) with the same plugins and fixture.
  foreach(t monitor_fusion_test monitor_early_test)
    add_executable(${t} ${t}.cc)
    target_link_libraries(${t} PRIVATE pmon::monitor_server pmon::flags
                          GTest::gtest GTest::gtest_main)
    target_compile_definitions(${t} PRIVATE
      PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
      PMON_PLUGIN_OUTPUT_DIR="${PMON_PLUGIN_OUTPUT_DIRECTORY}"
      PMON_SIM_EVAL_DATA="${CMAKE_BINARY_DIR}/sim_eval_data")
    add_dependencies(${t} pmon_hmm pmon_qualitative pmon_energy pmon)
    add_test(NAME ${t} COMMAND ${t} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
    set_tests_properties(${t} PROPERTIES FIXTURES_REQUIRED sim_eval_data TIMEOUT 120)
  endforeach()
endif()

# The monitor on its own: belief, novelty and `unknown` on the verdicts (the same fixture).
pmon_add_test(monitor_belief_test monitor_belief_test.cc
  LIBS pmon::monitor_server pmon_monitor_test_protos)
target_compile_definitions(monitor_belief_test PRIVATE
  PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(monitor_belief_test pmon_test_centroid)
