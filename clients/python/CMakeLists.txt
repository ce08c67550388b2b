# The Python client (Debian's python3-grpcio, python3-grpc-tools, python3-setuptools; run with
# /usr/bin/python3). Two ways to use it:
#  - from the build tree: stubs generated at build time (gen_stubs.py) into
#    ${CMAKE_CURRENT_BINARY_DIR}/gen, with gen and clients/python on PYTHONPATH;
#  - installed: `pip install ./clients/python` (pyproject.toml; setup.py generates the same stubs
#    with the same gen_stubs.py). The ctests install it into a venv in the build tree (offline:
#    --system-site-packages --no-build-isolation --no-index) and run against the installed package.
set(PMON_PYTHON /usr/bin/python3)
set(gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(GLOB _protos CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/proto/pmon/v1/*.proto)
set(_stamp ${gen}/.stubs)
add_custom_command(
  OUTPUT ${_stamp}
  COMMAND ${PMON_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gen_stubs.py --out ${gen} --stamp ${_stamp}
  DEPENDS ${_protos} ${CMAKE_SOURCE_DIR}/services/monitor/test/protos/grpc/health/v1/health.proto
          ${CMAKE_CURRENT_SOURCE_DIR}/gen_stubs.py
  COMMENT "gen_stubs.py: Python stubs of pmon.v1 and grpc.health.v1")
add_custom_target(pmon_python_stubs ALL DEPENDS ${_stamp})

if(PMON_BUILD_TESTS)
  set(venv ${CMAKE_CURRENT_BINARY_DIR}/venv)
  add_test(NAME python_client_install
    COMMAND ${PMON_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/install_venv.py
            --venv ${venv} --package ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python_client_install PROPERTIES FIXTURES_SETUP python_venv TIMEOUT 300)

  add_test(NAME python_client_test
    COMMAND ${CMAKE_COMMAND} -E env ${venv}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_client.py
            --server $<TARGET_FILE:pmon-monitor>
            --plugin-dir ${CMAKE_BINARY_DIR}/test_plugins
            --data ${CMAKE_SOURCE_DIR}/../shared/data/uci-robot-execution-failures/lp1.data
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(python_client_test PROPERTIES FIXTURES_REQUIRED python_venv TIMEOUT 120)
  add_custom_target(pmon_python_client_test_deps ALL DEPENDS pmon_python_stubs)
  add_dependencies(pmon_python_client_test_deps pmon-monitor pmon_test_centroid)
endif()

# The installed package's own files and helpers: stubs, shipped protos, the .pmds reader against
# `pmon simulate` and the C++ reader, the config helpers.
if(PMON_BUILD_TESTS AND TARGET pmon AND TARGET pmon_sim)
  add_test(NAME python_client_package_test
    COMMAND ${CMAKE_COMMAND} -E env ${venv}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_package.py
            --pmon $<TARGET_FILE:pmon> --dataset ${PMON_CLIENTS_SIM_DATASET}
            --source-dir ${CMAKE_SOURCE_DIR}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_client_package_test PROPERTIES
    FIXTURES_REQUIRED "python_venv;clients_sim_dataset" TIMEOUT 120)
endif()

# A simulated assembly through the server with the hmm plugin, when both are part of the build.
if(PMON_BUILD_TESTS AND TARGET pmon_sim AND TARGET pmon_hmm AND TARGET pmon)
  add_test(NAME python_sim_demo_test
    COMMAND ${CMAKE_COMMAND} -E env ${venv}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_sim_demo.py
            --pmon $<TARGET_FILE:pmon> --server $<TARGET_FILE:pmon-monitor>
            --plugin-dir ${PMON_PLUGIN_OUTPUT_DIRECTORY}
            --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(python_sim_demo_test PROPERTIES FIXTURES_REQUIRED python_venv TIMEOUT 180)
  add_dependencies(pmon_python_client_test_deps pmon pmon_hmm)
endif()

# TLS and bearer tokens from Python, with a CA made by the `openssl` CLI as docs/security.md says.
if(PMON_BUILD_TESTS AND TARGET pmon AND TARGET pmon_sim AND TARGET pmon_hmm)
  add_test(NAME python_client_security_test
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}/tests
            ${venv}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_security.py
            --server $<TARGET_FILE:pmon-monitor> --plugin-dir ${PMON_PLUGIN_OUTPUT_DIRECTORY}
            --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
            --data-dir ${CMAKE_BINARY_DIR}/clients --dataset ${PMON_CLIENTS_SIM_DATASET}
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(python_client_security_test PROPERTIES
    FIXTURES_REQUIRED "python_venv;clients_sim_dataset" TIMEOUT 120)
endif()
