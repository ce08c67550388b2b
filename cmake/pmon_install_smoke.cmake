# ctest install_smoke / deb_smoke (cmake/PmonPackage.cmake): the installed tree works from `/`.
#   cmake -DMODE=install -DBUILD=<build> -DWORK=<scratch> -P pmon_install_smoke.cmake
#     `cmake --install <build> --prefix <scratch>/prefix`, then the checks on that prefix;
#   cmake -DMODE=deb -DBUILD=<build> -DWORK=<scratch> -DCPACK=<cpack> -P pmon_install_smoke.cmake
#     `cpack -G DEB` into <scratch>, `dpkg-deb -x` into <scratch>/root, the checks on root/usr.
# The checks: `pmon task check` without a task finds the installed default (named in its --help),
# `pmon-monitor --help` runs (its libraries resolve), `pmon eval --help` names the default
# configuration, and the smallest `pmon demo` (one trial, 2 examples per event, no disturbances)
# trains all three plugins found in lib/pmon/plugins and runs a trial on the installed task. With
# -DCLIENT_TEST=<clients/python/tests/install_venv.py>, the installed Python client is also
# pip-installed (offline) into a venv and imported with its stubs, health_pb2 included.
cmake_minimum_required(VERSION 3.25)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})

if(MODE STREQUAL "install")
  execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "cmake --install failed (${rc}): ${err}")
  endif()
  set(P ${WORK}/prefix)
elseif(MODE STREQUAL "deb")
  execute_process(COMMAND ${CPACK} -G DEB --config ${BUILD}/CPackConfig.cmake -B ${WORK}
                  WORKING_DIRECTORY ${BUILD} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  file(GLOB debs ${WORK}/pmon_*.deb)
  list(LENGTH debs n)
  if(NOT rc EQUAL 0 OR NOT n EQUAL 1)
    message(FATAL_ERROR "cpack -G DEB failed (${rc}, ${n} pmon_*.deb): ${out}${err}")
  endif()
  execute_process(COMMAND dpkg-deb -f ${debs} Package Version Architecture Depends
                  OUTPUT_VARIABLE fields RESULT_VARIABLE rc)
  message(STATUS "${debs}:\n${fields}")
  if(NOT rc EQUAL 0 OR NOT fields MATCHES "Depends: [^\n]*libgrpc")
    message(FATAL_ERROR "the package's Depends do not name gRPC: ${fields}")
  endif()
  execute_process(COMMAND dpkg-deb -x ${debs} ${WORK}/root RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "dpkg-deb -x failed (${rc})")
  endif()
  set(P ${WORK}/root/usr)
else()
  message(FATAL_ERROR "MODE = '${MODE}'. Violated constraint: install or deb")
endif()

# Runs P/bin/<argv> from `/`; fails unless it exits with `expect` and its output matches `match`.
function(check expect match)
  string(REPLACE ";" " " line "${ARGN}")
  execute_process(COMMAND ${P}/bin/${ARGN} WORKING_DIRECTORY / RESULT_VARIABLE rc
                  OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc STREQUAL "${expect}" OR NOT "${out}${err}" MATCHES "${match}")
    message(FATAL_ERROR "from /: ${line}: exit ${rc} (want ${expect}), output not matching "
                        "'${match}':\n${out}\n${err}")
  endif()
  message(STATUS "ok from /: ${line}")
endfunction()

check(0 "task l_shape_planar: valid" pmon task check)
check(0 "${P}/share/pmon/tasks/l_shape_planar.textproto" pmon task check --help)
check(0 "${P}/share/pmon/eval/configs/sim_default.json|sim_default" pmon eval --help)
check(0 "pmon-monitor 0\\.1\\.0" pmon-monitor --version)
check(0 "pmon-plugin-host 0\\.1\\.0" pmon-plugin-host --version)
check(0 "pmon-scorbot" pmon-scorbot --help)
check(0 "pmon-dec" pmon-dec --help)
check(0 "reached the goal[^\n]*1 \\(nominal 1/1" pmon demo --trials 1 --examples-per-event 2 --no-disturbances --quiet
      --out ${WORK}/demo)

if(DEFINED CLIENT_TEST)
  execute_process(COMMAND /usr/bin/python3 ${CLIENT_TEST} --venv ${WORK}/venv
                          --package ${P}/share/pmon/clients/python
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pip install ${P}/share/pmon/clients/python failed (${rc}):\n${out}${err}")
  endif()
  message(STATUS "ok: pip install ${P}/share/pmon/clients/python; ${out}")
endif()
