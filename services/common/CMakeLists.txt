# pmon::service_common — what every pmon server shares: the absl ⇄ gRPC status mapping, the
# "listening on HOST:PORT" line, stop signals and graceful shutdown, health and reflection,
# --version. See include/pmon/service/serve.h.
add_library(pmon_service_common STATIC src/serve.cc src/status.cc src/limits.cc)
add_library(pmon::service_common ALIAS pmon_service_common)
target_include_directories(pmon_service_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_service_common
  PUBLIC gRPC::grpc++ absl::status Threads::Threads
  PRIVATE pmon::flags gRPC::grpc++_reflection)
target_compile_definitions(pmon_service_common PRIVATE PMON_VERSION="${PROJECT_VERSION}")

if(PMON_BUILD_TESTS)
  pmon_add_test(service_common_test test/service_common_test.cc LIBS pmon::service_common)
endif()
