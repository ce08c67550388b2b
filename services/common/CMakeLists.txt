# pmon::service_common — what every pmon server shares: the absl ⇄ gRPC status mapping, the
# "listening on HOST:PORT" line, stop signals and graceful shutdown, health and reflection,
# --version (include/pmon/service/serve.h); TLS, bearer tokens and roles on the server
# (security.h) and the client (client_security.h); the files a client may name (data_dirs.h);
# structured logging on spdlog (logging.h), the metrics endpoint (metrics.h) and the RPC
# interceptor that logs and counts every call (rpc_observer.h).
add_library(pmon_service_common STATIC
  src/client_security.cc
  src/data_dirs.cc
  src/limits.cc
  src/logging.cc
  src/metrics.cc
  src/rpc_observer.cc
  src/security.cc
  src/serve.cc
  src/status.cc)
add_library(pmon::service_common ALIAS pmon_service_common)
target_include_directories(pmon_service_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_service_common
  PUBLIC gRPC::grpc++ absl::status absl::statusor prometheus-cpp::core Threads::Threads
  PRIVATE pmon::flags gRPC::grpc++_reflection spdlog::spdlog civetweb::civetweb-cpp CLI11::CLI11
          PkgConfig::NETTLE nlohmann_json::nlohmann_json absl::strings)
target_compile_definitions(pmon_service_common PRIVATE PMON_VERSION="${PROJECT_VERSION}")

# pmon::throwaway_ca — a throwaway CA, server certificate and tokens (OpenSSL's libcrypto) for the
# runs that supervise their own servers: pmon demo, the load bench, the security tests.
add_library(pmon_throwaway_ca STATIC src/throwaway_ca.cc)
add_library(pmon::throwaway_ca ALIAS pmon_throwaway_ca)
target_link_libraries(pmon_throwaway_ca PUBLIC pmon::service_common
  PRIVATE pmon::flags OpenSSL::Crypto absl::strings)

if(PMON_BUILD_TESTS)
  pmon_add_test(service_common_test test/service_common_test.cc LIBS pmon::service_common)
  pmon_add_test(security_test test/security_test.cc test/data_dirs_test.cc
    LIBS pmon::throwaway_ca pmon::grpc_monitor pmon::grpc_scorbot pmon::grpc_controller)
  pmon_add_test(service_observe_test test/observe_test.cc
    LIBS pmon::service_common nlohmann_json::nlohmann_json)
  # The Grafana dashboard queries only metric families the servers export.
  find_program(PMON_PYTHON3 python3 REQUIRED)
  add_test(NAME grafana_dashboard_metrics
           COMMAND ${PMON_PYTHON3} ${CMAKE_SOURCE_DIR}/grafana/check_dashboard.py ${CMAKE_SOURCE_DIR})
endif()
