# The "energy" monitor plugin (Dutré, Bruyninckx & De Schutter 1996) and the planar contact
# geometry it shares with the "qualitative" plugin (pmon_contact_geometry). docs/energy.md.
add_library(pmon_contact_geometry STATIC src/contact_geometry.cc)
add_library(pmon::contact_geometry ALIAS pmon_contact_geometry)
set_target_properties(pmon_contact_geometry PROPERTIES POSITION_INDEPENDENT_CODE ON
                                                       CXX_VISIBILITY_PRESET hidden)
target_include_directories(pmon_contact_geometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(pmon_contact_geometry PUBLIC pmon::framework PRIVATE pmon::flags)

pmon_add_plugin(pmon_energy src/energy_plugin.cc)
pmon_plugin_options(pmon_energy src/energy_options.proto)
target_link_libraries(pmon_energy PRIVATE pmon::contact_geometry nlohmann_json::nlohmann_json)

if(PMON_BUILD_TESTS AND EXISTS ${CMAKE_SOURCE_DIR}/sim/CMakeLists.txt)
  pmon_add_test(energy_test test/energy_test.cc
    LIBS pmon::contact_geometry pmon::sim pmon::framework)
  add_dependencies(energy_test pmon_energy)
endif()

# The accuracy tool behind the figures in docs/energy.md and docs/qualitative.md.
add_executable(monitor_accuracy test/monitor_accuracy.cc)
target_link_libraries(monitor_accuracy PRIVATE pmon::framework pmon::flags)
