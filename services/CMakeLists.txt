# The servers. Each service folder is added when it exists, so each can land on its own.
add_subdirectory(common)
add_subdirectory(plugin_host)
add_subdirectory(monitor)
foreach(dir scorbot dec)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
