# The "qualitative" monitor plugin (McCarragher & Asada 1993): its model (pmon_qualitative_core,
# tested directly) and the plugin. Uses the planar contact geometry of pmon::geometry (geometry/).
# docs/qualitative.md.
add_library(pmon_qualitative_core STATIC src/qualitative_model.cc)
set_target_properties(pmon_qualitative_core PROPERTIES POSITION_INDEPENDENT_CODE ON
                                                       CXX_VISIBILITY_PRESET hidden)
target_include_directories(pmon_qualitative_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(pmon_qualitative_core PUBLIC pmon::framework pmon::geometry
                                            PRIVATE pmon::flags)

pmon_add_plugin(pmon_qualitative src/qualitative_plugin.cc)
pmon_plugin_options(pmon_qualitative src/qualitative_options.proto)
target_link_libraries(pmon_qualitative PRIVATE pmon_qualitative_core nlohmann_json::nlohmann_json)

if(PMON_BUILD_TESTS AND EXISTS ${CMAKE_SOURCE_DIR}/sim/CMakeLists.txt)
  pmon_add_test(qualitative_test test/qualitative_test.cc
    LIBS pmon_qualitative_core pmon::sim pmon::framework nlohmann_json::nlohmann_json)
  target_include_directories(qualitative_test PRIVATE ${CMAKE_SOURCE_DIR}/plugins/energy/test)
  add_dependencies(qualitative_test pmon_qualitative pmon_energy)
endif()
