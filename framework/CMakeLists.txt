# pmon::framework — the library every other part links. Shared, so that the host and every plugin
# share one copy of its code and of the protobuf descriptors it registers.
add_library(pmon_framework SHARED
  src/atomic_file.cc
  src/dataset.cc
  src/event_detector.cc
  src/features.cc
  src/fusion.cc
  src/fusion_calibration.cc
  src/model_blob.cc
  src/monitor_plugin.cc
  src/observation_length.cc
  src/pipeline.cc
  src/plugin_loader.cc
  src/sensor_batch.cc
  src/signal.cc
  src/task_model.cc
  src/uci.cc)
add_library(pmon::framework ALIAS pmon_framework)
target_include_directories(pmon_framework PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pmon_framework
  PUBLIC pmon::proto absl::status absl::statusor Boost::headers
  PRIVATE pmon::flags PkgConfig::FFTW3 nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})

# Install rules of the plugin SDK (pmon_framework, pmon_proto, headers, CMake package).
include(PmonInstall)

if(PMON_BUILD_TESTS)
  add_subdirectory(test)
endif()
