# pmon::dec — the discrete event controller. docs/dec.md.
#   pmon_dec_core: the state machine (trial), its decisions, the Controller over the link
#                  interfaces (links.h) — no gRPC calls, no simulator; what the tests drive with
#                  fakes. (It links pmon::grpc_* for the messages of controller/monitor/scorbot
#                  .proto, which proto/ builds into the service libraries.)
#   pmon_dec:      the gRPC links (pmon-scorbot, pmon-monitor) and the ControllerService;
#   pmon-dec:      the binary.
add_library(pmon_dec_core STATIC src/controller.cc src/decide.cc src/request_checks.cc src/stop.cc
            src/trial.cc src/trial_listen.cc)
add_library(pmon::dec_core ALIAS pmon_dec_core)
target_include_directories(pmon_dec_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_dec_core
  PUBLIC pmon::framework pmon::geometry pmon::proto pmon::grpc_controller pmon::grpc_monitor
         pmon::grpc_scorbot absl::status absl::statusor absl::strings
  PRIVATE pmon::flags)

add_library(pmon_dec STATIC src/grpc_links.cc src/observe.cc src/service.cc)
add_library(pmon::dec ALIAS pmon_dec)
target_link_libraries(pmon_dec
  PUBLIC pmon::dec_core pmon::service_common gRPC::grpc++ Threads::Threads
  PRIVATE pmon::flags)

add_executable(pmon-dec src/main.cc)
target_link_libraries(pmon-dec PRIVATE pmon::dec pmon::service_common pmon::paths pmon::flags CLI11::CLI11)

if(PMON_BUILD_TESTS)
  pmon_add_test(dec_test test/decide_test.cc test/trial_test.cc LIBS pmon::dec_core)
endif()
