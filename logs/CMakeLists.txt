# pmon::logs — recorded F/T text logs and their labels in and out of pmon datasets
# (`pmon log import` / `pmon log export`, tools/pmon/log_commands.cc; docs/recorded-logs.md).
add_library(pmon_logs
  src/text_log.cc
  src/log_import.cc)
add_library(pmon::logs ALIAS pmon_logs)
target_include_directories(pmon_logs PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pmon_logs
  PUBLIC pmon::framework absl::status absl::statusor absl::strings
  PRIVATE pmon::flags)

if(PMON_BUILD_TESTS)
  pmon_add_test(logs_test test/text_log_test.cc test/log_import_test.cc LIBS pmon::logs)
endif()
