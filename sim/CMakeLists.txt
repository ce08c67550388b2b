# pmon::sim — the simulated Scorbot cell (MuJoCo), its ground-truth labeller and the dataset
# generator. See docs/simulation.md.
# Debian 12's mujoco-config names /usr/include/libqhull_r/ (a private dependency of MuJoCo, absent
# unless libqhull-dev is installed) in INTERFACE_INCLUDE_DIRECTORIES; CMake refuses a missing path.
# <mujoco/mujoco.h> needs none of qhull, so drop it.
get_target_property(_mj_inc mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
if(_mj_inc)
  list(FILTER _mj_inc EXCLUDE REGEX "libqhull")
  set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_mj_inc}")
endif()

add_library(pmon_sim STATIC
  src/cell.cc
  src/chain.cc
  src/generator.cc
  src/physical_fault.cc
  src/pictures.cc)
add_library(pmon::sim ALIAS pmon_sim)
target_include_directories(pmon_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_sim PUBLIC pmon::framework pmon::geometry PRIVATE mujoco::mujoco pmon::report pmon::flags
                                                      Threads::Threads)

if(PMON_BUILD_TESTS)
  pmon_add_test(sim_test test/sim_test.cc test/physical_fault_test.cc LIBS pmon::sim pmon::framework)
  target_compile_definitions(sim_test PRIVATE PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_include_directories(sim_test PRIVATE ${CMAKE_SOURCE_DIR}/geometry/test)  # hand_poses.h
endif()
