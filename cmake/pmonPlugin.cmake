# pmon_add_monitor_plugin(NAME [OUTPUT_DIRECTORY dir] SOURCES...): a monitor plugin built out of
# tree against an installed pmon (find_package(pmon)). It is a MODULE library named
# libpmon_<NAME>.so, so that a server finds it as plugin "<NAME>" in its plugin directory; hidden
# visibility, so it exports only what PMON_EXPORT_MONITOR marks; C++20, as the headers need.
# The target is pmon_<NAME>.
function(pmon_add_monitor_plugin name)
  cmake_parse_arguments(P "" "OUTPUT_DIRECTORY" "" ${ARGN})
  if(NOT name MATCHES "^[a-z0-9_]+$")
    message(FATAL_ERROR "pmon_add_monitor_plugin: NAME '${name}' must match [a-z0-9_]+")
  endif()
  set(target pmon_${name})
  add_library(${target} MODULE ${P_UNPARSED_ARGUMENTS})
  set_target_properties(${target} PROPERTIES
    PREFIX "lib"
    OUTPUT_NAME pmon_${name}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  if(P_OUTPUT_DIRECTORY)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${P_OUTPUT_DIRECTORY})
  endif()
  target_compile_features(${target} PRIVATE cxx_std_20)
  target_link_libraries(${target} PRIVATE pmon::sdk)
  pmon_plugin_link_options(${target})
endfunction()

# A plugin registers its options' protobuf descriptors in the process-wide pool when it is loaded:
# it must never be unmapped (the pool would point into freed memory, and a second load would
# register them twice, which protobuf aborts on). -z nodelete keeps it mapped after dlclose.
function(pmon_plugin_link_options target)
  target_link_options(${target} PRIVATE "LINKER:-z,nodelete")
endfunction()

# pmon_plugin_options(TARGET proto...): compiles the plugin's own options messages (.proto files
# beside its sources, no imports beyond protobuf's) into TARGET; include them as "<stem>.pb.h".
# Name each file after the plugin (e.g. knn_options.proto): the name is its key in the pool.
function(pmon_plugin_options target)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${target}_proto)
  file(MAKE_DIRECTORY ${out})
  foreach(p ${ARGN})
    get_filename_component(abs ${p} ABSOLUTE)
    get_filename_component(dir ${abs} DIRECTORY)
    get_filename_component(stem ${p} NAME_WE)
    add_custom_command(
      OUTPUT ${out}/${stem}.pb.cc ${out}/${stem}.pb.h
      COMMAND protobuf::protoc --proto_path=${dir} --cpp_out=${out} ${abs}
      DEPENDS ${abs}
      COMMENT "protoc ${p}")
    target_sources(${target} PRIVATE ${out}/${stem}.pb.cc)
  endforeach()
  target_include_directories(${target} PRIVATE ${out})
endfunction()
