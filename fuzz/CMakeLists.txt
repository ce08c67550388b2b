# libFuzzer targets, one per parser that reads untrusted bytes. Built only in a clang build with
# -DPMON_BUILD_FUZZERS=ON, where the whole tree is compiled with -fsanitize=fuzzer-no-link plus
# ASan/UBSan (scripts/fuzz.sh sets that up in build-fuzz/ and runs every target). Each target has
# a seed corpus in corpus/<target>/.
if(NOT PMON_BUILD_FUZZERS)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PMON_BUILD_FUZZERS needs clang (libFuzzer): configure with CXX=clang++")
endif()

function(pmon_add_fuzzer name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(${name} ${F_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE pmon::flags ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_property(GLOBAL APPEND PROPERTY PMON_FUZZERS ${name})
endfunction()

pmon_add_fuzzer(task_text_fuzzer task_text_fuzzer.cc LIBS pmon::framework)
pmon_add_fuzzer(model_blob_fuzzer model_blob_fuzzer.cc LIBS pmon::framework)
pmon_add_fuzzer(dataset_fuzzer dataset_fuzzer.cc LIBS pmon::framework)
pmon_add_fuzzer(uci_fuzzer uci_fuzzer.cc LIBS pmon::framework)
pmon_add_fuzzer(csv_log_fuzzer csv_log_fuzzer.cc LIBS pmon::framework)
pmon_add_fuzzer(hmm_model_json_fuzzer hmm_model_json_fuzzer.cc LIBS pmon::hmm_core)
pmon_add_fuzzer(config_fuzzer config_fuzzer.cc LIBS pmon::framework)
pmon_add_fuzzer(text_log_fuzzer text_log_fuzzer.cc LIBS pmon::logs)
# The validator's functions live in the monitor server's library (proto_convert.h is its private
# header).
pmon_add_fuzzer(monitor_request_fuzzer monitor_request_fuzzer.cc LIBS pmon::monitor_server)
target_include_directories(monitor_request_fuzzer PRIVATE ${PROJECT_SOURCE_DIR}/services/monitor/src)

foreach(plugin hmm qualitative energy)
  pmon_add_fuzzer(${plugin}_model_fuzzer plugin_model_fuzzer.cc LIBS pmon::framework)
  target_compile_definitions(${plugin}_model_fuzzer PRIVATE
    PMON_FUZZ_PLUGIN="${plugin}"
    PMON_FUZZ_PLUGIN_DIR="${PMON_PLUGIN_OUTPUT_DIRECTORY}"
    PMON_FUZZ_TASK="${PROJECT_SOURCE_DIR}/tasks/l_shape_planar.textproto")
  add_dependencies(${plugin}_model_fuzzer pmon_${plugin})
endforeach()

get_property(fuzzers GLOBAL PROPERTY PMON_FUZZERS)
add_custom_target(pmon_fuzzers DEPENDS ${fuzzers})
