# framework/ is two libraries (docs/sdk.md):
#   pmon::sdk    — what a plugin author needs: signals, the feature view, the plugin interface and
#                  its lifecycle, the export macro, the model blob, status, the task model, typed
#                  options and the plugin helpers. Installed and exported for find_package(pmon).
#   pmon::engine — the host: feature stages (FFTW3), event detector, pipeline, fusion, the plugin
#                  guard and loader, dataset I/O, the UCI reader, configuration files (YAML).
# pmon::framework links both, for the host's own targets. The headers of both keep the include
# path pmon/framework/<name>.h. Shared, so that the host and every plugin share one copy of the
# code and of the protobuf descriptors it registers.
add_library(pmon_sdk SHARED
  sdk/src/atomic_file.cc
  sdk/src/model_blob.cc
  sdk/src/monitor_plugin.cc
  sdk/src/options.cc
  sdk/src/plugin_helpers.cc
  sdk/src/signal.cc
  sdk/src/task_model.cc)
add_library(pmon::sdk ALIAS pmon_sdk)
target_include_directories(pmon_sdk PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/sdk/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pmon_sdk
  PUBLIC pmon::proto absl::status absl::statusor Boost::headers
  PRIVATE pmon::flags ZLIB::ZLIB)

find_package(yaml-cpp REQUIRED)
add_library(pmon_engine SHARED
  engine/src/config.cc
  engine/src/dataset.cc
  engine/src/early_verdict.cc
  engine/src/elf_check.cc
  engine/src/event_detector.cc
  engine/src/features.cc
  engine/src/fusion.cc
  engine/src/fusion_calibration.cc
  engine/src/guarded_monitor.cc
  engine/src/observation_length.cc
  engine/src/pipeline.cc
  engine/src/plugin_loader.cc
  engine/src/sensor_batch.cc
  engine/src/uci.cc)
add_library(pmon::engine ALIAS pmon_engine)
target_include_directories(pmon_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/engine/include>)
target_link_libraries(pmon_engine
  PUBLIC pmon::sdk
  PRIVATE pmon::flags PkgConfig::FFTW3 PkgConfig::LIBELF nlohmann_json::nlohmann_json yaml-cpp ${CMAKE_DL_LIBS})

add_library(pmon_framework INTERFACE)
add_library(pmon::framework ALIAS pmon_framework)
target_link_libraries(pmon_framework INTERFACE pmon::sdk pmon::engine)
add_dependencies(pmon_framework pmon_sdk pmon_engine)

# Install rules of the plugin SDK (pmon_sdk, pmon_proto, headers, CMake package).
include(PmonInstall)

if(PMON_BUILD_TESTS)
  add_subdirectory(test)
endif()
