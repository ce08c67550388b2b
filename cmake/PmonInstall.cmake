# The plugin SDK: `cmake --install <build> --prefix X` (component "sdk") installs the SDK's headers
# (framework/sdk/include), libpmon_sdk and libpmon_proto with the generated message headers and
# .proto files, and a CMake package, so that find_package(pmon) gives pmon::sdk and
# pmon_add_monitor_plugin() (cmake/pmonPlugin.cmake) to build a monitor plugin out of tree. The
# engine (pmon::engine) is not installed: a plugin never links it.
# Included from framework/CMakeLists.txt once pmon_sdk and pmon_proto exist.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(PMON_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/pmon)

target_include_directories(pmon_proto PUBLIC $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(pmon_sdk pmon_proto PROPERTIES
  INSTALL_RPATH "$ORIGIN"
)
set_target_properties(pmon_sdk PROPERTIES EXPORT_NAME sdk)
set_target_properties(pmon_proto PROPERTIES EXPORT_NAME proto)

install(TARGETS pmon_sdk pmon_proto EXPORT pmonTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT sdk
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT sdk
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT sdk
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/framework/sdk/include/pmon
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT sdk)
install(DIRECTORY ${PROJECT_BINARY_DIR}/proto/gen/pmon/v1
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pmon COMPONENT sdk
  FILES_MATCHING PATTERN "*.pb.h"
  # The service APIs' messages live in pmon_grpc_<name>, which the SDK does not install.
  PATTERN "*.grpc.pb.h" EXCLUDE PATTERN "monitor.pb.h" EXCLUDE PATTERN "scorbot.pb.h" EXCLUDE
  PATTERN "controller.pb.h" EXCLUDE)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/proto/pmon/v1
  DESTINATION ${CMAKE_INSTALL_DATADIR}/pmon/proto/pmon COMPONENT sdk
  FILES_MATCHING PATTERN "*.proto")
install(EXPORT pmonTargets NAMESPACE pmon:: DESTINATION ${PMON_INSTALL_CMAKEDIR} COMPONENT sdk)

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/pmonConfig.cmake.in
  ${CMAKE_BINARY_DIR}/cmake/pmonConfig.cmake INSTALL_DESTINATION ${PMON_INSTALL_CMAKEDIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cmake/pmonConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cmake/pmonConfig.cmake
              ${CMAKE_BINARY_DIR}/cmake/pmonConfigVersion.cmake
              ${CMAKE_CURRENT_LIST_DIR}/pmonPlugin.cmake
  DESTINATION ${PMON_INSTALL_CMAKEDIR} COMPONENT sdk)
