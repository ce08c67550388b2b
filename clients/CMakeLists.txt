# The clients: Python (clients/python) and Node.js (clients/node), each tested against a real
# pmon-monitor process on 127.0.0.1. Both .pmds readers are checked against a dataset written by
# `pmon simulate` (the fixture below) and read back by the C++ reader (`pmon dataset info`).
if(PMON_BUILD_TESTS AND TARGET pmon AND TARGET pmon_sim)
  set(PMON_CLIENTS_SIM_DATASET ${CMAKE_CURRENT_BINARY_DIR}/sim_e4e5.pmds)
  add_test(NAME clients_sim_dataset
    COMMAND $<TARGET_FILE:pmon> simulate --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
            --events e4,e5 --examples-per-event 2 --seed 31 --quiet
            --out ${PMON_CLIENTS_SIM_DATASET})
  set_tests_properties(clients_sim_dataset PROPERTIES FIXTURES_SETUP clients_sim_dataset)
endif()

add_subdirectory(python)
add_subdirectory(node)
