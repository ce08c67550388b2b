# The "energy" monitor plugin (Dutré, Bruyninckx & De Schutter 1996). Its contact geometry is
# pmon::geometry (geometry/), linked statically. docs/energy.md.

pmon_add_plugin(pmon_energy src/energy_plugin.cc)
pmon_plugin_options(pmon_energy src/energy_options.proto)
target_link_libraries(pmon_energy PRIVATE pmon::geometry nlohmann_json::nlohmann_json)

if(PMON_BUILD_TESTS AND EXISTS ${CMAKE_SOURCE_DIR}/sim/CMakeLists.txt)
  pmon_add_test(energy_test test/energy_test.cc
    LIBS pmon::geometry pmon::sim pmon::framework)
  add_dependencies(energy_test pmon_energy)
endif()

# The accuracy tool behind the figures in docs/energy.md and docs/qualitative.md.
add_executable(monitor_accuracy test/monitor_accuracy.cc)
target_link_libraries(monitor_accuracy PRIVATE pmon::framework pmon::flags)
