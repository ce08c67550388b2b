cmake_minimum_required(VERSION 3.25)
project(pmon VERSION 0.1.0 LANGUAGES C CXX)

# One build for the whole of pmon. Every component is one target with a pmon:: alias; plugins are
# MODULE libraries loaded at run time through Boost.DLL. See docs/ and ../shared/DESIGN.md.

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Everything lands in one place so the binaries find the plugins beside them.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(PMON_PLUGIN_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)

option(PMON_BUILD_TESTS "Build the tests" ON)
option(PMON_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(PMON_BUILD_FUZZERS "Build the libFuzzer targets (clang; scripts/fuzz.sh)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PmonDependencies)
include(PmonFlags)

if(PMON_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
endif()

add_subdirectory(proto)
add_subdirectory(framework)
add_subdirectory(paths)

# The remaining rooms are added as they exist, so each component can land on its own.
foreach(dir report geometry belief novelty plugins/hmm plugins/qualitative plugins/energy sim logs eval
            services demo tools bench clients tests fuzz)
  if(dir STREQUAL "bench" AND NOT PMON_BUILD_BENCHMARKS)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# Installing the tools, the plugins and their data, and the Debian package (after every target).
include(PmonPackage)
