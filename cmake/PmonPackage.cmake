# pmon as an installed tool (issue 18): `cmake --install BUILD --prefix P` and `cpack -G DEB`.
# Included once, at the end of the top-level CMakeLists.txt, after every target exists. The plugin
# SDK's rules (headers, libpmon_framework, libpmon_proto, the .proto files, the CMake package) are
# cmake/PmonInstall.cmake's; this file adds what a user runs:
#
#   P/bin/               pmon pmon-monitor pmon-plugin-host pmon-scorbot pmon-dec
#   P/lib/               the other shared libraries they link (gRPC service stubs, HMM kernels)
#   P/lib/pmon/plugins/  the monitor plugins (libpmon_hmm.so, libpmon_qualitative.so, …)
#   P/share/pmon/        tasks/, eval/configs/, proto/ (+ grpc/health/v1/health.proto),
#                        clients/python/ (pip install P/share/pmon/clients/python)
#
# Every binary finds tasks, configs and plugins relative to itself (paths/include/pmon/paths/
# paths.h), so the tree is relocatable: RPATHs are $ORIGIN-relative and nothing names P.
include(GNUInstallDirs)

# The resolver looks in <exe>/../lib/pmon/plugins and <exe>/../share/pmon: fixed, not LIBDIR.
set(PMON_INSTALL_PLUGINDIR lib/pmon/plugins)
set(PMON_INSTALL_DATADIR share/pmon)

# Every target defined under `dir`, recursively.
function(pmon_collect_targets dir out)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    pmon_collect_targets(${sub} sub_targets)
    list(APPEND targets ${sub_targets})
  endforeach()
  set(${out} ${targets} PARENT_SCOPE)
endfunction()
pmon_collect_targets(${PROJECT_SOURCE_DIR} _pmon_all_targets)

file(RELATIVE_PATH _pmon_bin_to_lib /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
file(RELATIVE_PATH _pmon_plugins_to_lib /${PMON_INSTALL_PLUGINDIR} /${CMAKE_INSTALL_LIBDIR})

# Binaries.
foreach(exe pmon pmon-monitor pmon-plugin-host pmon-scorbot pmon-dec)
  if(TARGET ${exe})
    set_target_properties(${exe} PROPERTIES INSTALL_RPATH "$ORIGIN/${_pmon_bin_to_lib}")
    install(TARGETS ${exe} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
  endif()
endforeach()

# Plugins: the MODULE libraries pmon_add_plugin() puts in the build's plugin folder (the test
# plugins have their own folder and are not installed). Shared libraries: those the SDK does not
# export (it gives its targets an EXPORT_NAME).
foreach(t ${_pmon_all_targets})
  get_target_property(type ${t} TYPE)
  if(type STREQUAL "MODULE_LIBRARY")
    get_target_property(out ${t} LIBRARY_OUTPUT_DIRECTORY)
    if(out STREQUAL PMON_PLUGIN_OUTPUT_DIRECTORY)
      set_target_properties(${t} PROPERTIES INSTALL_RPATH "$ORIGIN/${_pmon_plugins_to_lib}")
      install(TARGETS ${t} LIBRARY DESTINATION ${PMON_INSTALL_PLUGINDIR} COMPONENT runtime)
    endif()
  elseif(type STREQUAL "SHARED_LIBRARY")
    get_target_property(exported ${t} EXPORT_NAME)
    if(NOT exported)
      set_target_properties(${t} PROPERTIES INSTALL_RPATH "$ORIGIN")
      install(TARGETS ${t} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime)
    endif()
  endif()
endforeach()

# Data: task files, evaluation configurations, the health protocol beside pmon's protos (which the
# SDK installs in share/pmon/proto/pmon/v1), the Python client's source.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/tasks/ DESTINATION ${PMON_INSTALL_DATADIR}/tasks
  COMPONENT runtime FILES_MATCHING PATTERN "*.textproto")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/eval/configs/ DESTINATION ${PMON_INSTALL_DATADIR}/eval/configs
  COMPONENT runtime FILES_MATCHING PATTERN "*.json")
install(FILES ${PROJECT_SOURCE_DIR}/services/monitor/test/protos/grpc/health/v1/health.proto
  DESTINATION ${PMON_INSTALL_DATADIR}/proto/grpc/health/v1 COMPONENT runtime)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/clients/python/ DESTINATION ${PMON_INSTALL_DATADIR}/clients/python
  COMPONENT runtime
  PATTERN "__pycache__" EXCLUDE PATTERN "*.egg-info" EXCLUDE PATTERN "build" EXCLUDE PATTERN ".gitignore" EXCLUDE
  PATTERN "CMakeLists.txt" EXCLUDE PATTERN "tests" EXCLUDE)

# The Debian package: one pmon_<version>_<arch>.deb with every component, installed under /usr.
# Library dependencies from the binaries (dpkg-shlibdeps, Debian 12's package names); pmon's own
# libraries are private (found through the RPATHs).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME pmon)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "pmon")
set(CPACK_PACKAGE_CONTACT "pmon maintainers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Process monitor for robotic assembly: HMM event recognition on wrist force/torque")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS
    ${PROJECT_BINARY_DIR}/lib ${PMON_PLUGIN_OUTPUT_DIRECTORY})
# The Python client's run-time needs (pip install /usr/share/pmon/clients/python).
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS
    "python3, python3-grpcio, python3-protobuf, python3-grpc-tools, python3-setuptools")
include(CPack)

# install_smoke / deb_smoke: install into a fresh prefix (or build and unpack the .deb) and run the
# tools from `/` (cmake/pmon_install_smoke.cmake).
if(PMON_BUILD_TESTS)
  add_test(NAME install_smoke
    COMMAND ${CMAKE_COMMAND} -DMODE=install -DBUILD=${PROJECT_BINARY_DIR}
            -DWORK=${PROJECT_BINARY_DIR}/install_smoke
            -DCLIENT_TEST=${PROJECT_SOURCE_DIR}/clients/python/tests/install_venv.py
            -P ${CMAKE_CURRENT_LIST_DIR}/pmon_install_smoke.cmake)
  add_test(NAME deb_smoke
    COMMAND ${CMAKE_COMMAND} -DMODE=deb -DBUILD=${PROJECT_BINARY_DIR} -DCPACK=${CMAKE_CPACK_COMMAND}
            -DWORK=${PROJECT_BINARY_DIR}/deb_smoke
            -P ${CMAKE_CURRENT_LIST_DIR}/pmon_install_smoke.cmake)
  # Both install the whole build: everything must be built (ctest after a full build), and they
  # are not run in parallel with each other (the .deb step runs cpack in the build folder).
  set_tests_properties(install_smoke deb_smoke PROPERTIES TIMEOUT 300 RUN_SERIAL ON)
endif()
