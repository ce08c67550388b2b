# pmon::scorbot — the Scorbot driver (state machine, watchdog, back ends, gRPC service) and the
# pmon-scorbot binary. The MuJoCo back end is built when the simulated cell (pmon_sim) exists.
add_library(pmon_scorbot STATIC
  src/cell_clock.cc
  src/driver.cc
  src/driver_metrics.cc
  src/fault_injector.cc
  src/replay_backend.cc
  src/server.cc
  src/state_machine.cc)
add_library(pmon::scorbot ALIAS pmon_scorbot)
target_include_directories(pmon_scorbot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_scorbot
  PUBLIC pmon::framework pmon::geometry pmon::grpc_scorbot pmon::service_common gRPC::grpc++
         absl::strings
         Threads::Threads
  PRIVATE pmon::flags)
if(TARGET pmon_sim)
  target_sources(pmon_scorbot PRIVATE src/sim_backend.cc)
  target_link_libraries(pmon_scorbot PUBLIC pmon_sim)
  target_compile_definitions(pmon_scorbot PUBLIC PMON_SCORBOT_HAVE_SIM=1)
endif()

add_executable(pmon-scorbot src/main.cc src/limit_flags.cc)
target_link_libraries(pmon-scorbot PRIVATE pmon::scorbot pmon::service_common pmon::paths pmon::flags CLI11::CLI11)

if(PMON_BUILD_TESTS)
  add_subdirectory(test)
endif()
