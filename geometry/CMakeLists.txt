# pmon::geometry — planar geometry of a task: pose, twist, contact geometry (the model-based
# monitors), the contact map (the simulator's labeller), the transfer twist (the DEC and the
# simulator's oracle). No physics, no gRPC: links the framework's task model only. Static, with
# hidden visibility, so that the MODULE plugins (energy, qualitative) link it without exporting it.
add_library(pmon_geometry STATIC
  src/contact_geometry.cc
  src/contact_map.cc
  src/transfer.cc)
add_library(pmon::geometry ALIAS pmon_geometry)
set_target_properties(pmon_geometry PROPERTIES POSITION_INDEPENDENT_CODE ON
                                               CXX_VISIBILITY_PRESET hidden
                                               VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(pmon_geometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_geometry PUBLIC pmon::framework PRIVATE pmon::flags)

if(PMON_BUILD_TESTS)
  pmon_add_test(geometry_test test/geometry_test.cc test/contact_map_test.cc LIBS pmon::geometry)
  target_include_directories(geometry_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/test)
  target_compile_definitions(geometry_test PRIVATE PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
