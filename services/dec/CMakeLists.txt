# pmon::dec — the discrete event controller (library, pmon-dec binary, tests). docs/demo.md.
add_library(pmon_dec STATIC src/controller.cc)
add_library(pmon::dec ALIAS pmon_dec)
target_include_directories(pmon_dec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_dec
  PUBLIC pmon::framework pmon::sim pmon::grpc_controller pmon::grpc_monitor pmon::grpc_scorbot
         pmon::service_common gRPC::grpc++ absl::strings Threads::Threads
  PRIVATE pmon::flags)

add_executable(pmon-dec src/main.cc)
target_link_libraries(pmon-dec PRIVATE pmon::dec pmon::service_common pmon::flags CLI11::CLI11)

if(PMON_BUILD_TESTS)
  pmon_add_test(dec_test test/decide_test.cc LIBS pmon::dec)
endif()
