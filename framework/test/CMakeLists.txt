# Test plugins are real MODULE libraries, written apart from the real plugins so that no server
# lists them.
set(PMON_TEST_PLUGIN_DIR ${CMAKE_BINARY_DIR}/test_plugins)
foreach(p centroid not_a null_factory wrong_version)
  set(src plugins/${p}_plugin.cc)
  if(p STREQUAL "not_a")
    set(src plugins/not_a_plugin.cc)
  endif()
  add_library(pmon_test_${p} MODULE ${src})
  set_target_properties(pmon_test_${p} PROPERTIES
    OUTPUT_NAME pmon_${p}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${PMON_TEST_PLUGIN_DIR})
  target_link_libraries(pmon_test_${p} PRIVATE pmon::sdk pmon::flags nlohmann_json::nlohmann_json)
  pmon_plugin_link_options(pmon_test_${p})
endforeach()
pmon_plugin_options(pmon_test_centroid plugins/centroid_options.proto)

pmon_add_test(framework_test
  dataset_test.cc
  early_verdict_test.cc
  elf_check_test.cc
  event_detector_test.cc
  features_test.cc
  feature_options_test.cc
  config_test.cc
  fusion_test.cc
  guarded_monitor_test.cc
  model_blob_test.cc
  options_test.cc
  observation_length_test.cc
  pipeline_test.cc
  plugin_loader_test.cc
  signal_test.cc
  task_model_test.cc
  LIBS pmon::framework nlohmann_json::nlohmann_json)
target_compile_definitions(framework_test PRIVATE
  PMON_TEST_PLUGIN_DIR="${PMON_TEST_PLUGIN_DIR}"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Its own binary: the allocation counter of the driver's hot-path tests (one home) replaces
# operator new, to count the early verdicts' allocations.
pmon_add_test(early_alloc_test early_alloc_test.cc
  ${CMAKE_SOURCE_DIR}/services/scorbot/test/alloc_counter.cc LIBS pmon::framework)
target_include_directories(early_alloc_test PRIVATE ${CMAKE_SOURCE_DIR}/services/scorbot/test)
target_compile_definitions(early_alloc_test PRIVATE
  PMON_TEST_PLUGIN_DIR="${PMON_TEST_PLUGIN_DIR}"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(early_alloc_test pmon_test_centroid)
# Its own binary: it interposes fsync(2), which no other test should see.
pmon_add_test(atomic_file_test atomic_file_test.cc LIBS pmon::sdk ${CMAKE_DL_LIBS})

add_dependencies(framework_test pmon_test_centroid pmon_test_not_a pmon_test_null_factory
                 pmon_test_wrong_version)
