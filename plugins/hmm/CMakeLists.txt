# pmon::hmm_core — Gaussian HMMs, Baum–Welch, recognition (Eigen); the "hmm" monitor plugin over
# it; and their tests. docs/hmm.md describes the model and the numerics.
add_library(pmon_hmm_core STATIC
  src/baum_welch.cc
  src/gaussian_hmm.cc
  src/init.cc
  src/kernels_baseline.cc
  src/model_io.cc)
add_library(pmon::hmm_core ALIAS pmon_hmm_core)
# Hidden, like the plugin it is linked into: a process that has its own copy of these classes or of
# the same Eigen instances (a test or tool linking pmon_hmm_core and loading libpmon_hmm.so) must
# not have the plugin's calls bound to that copy by the dynamic linker.
set_target_properties(pmon_hmm_core PROPERTIES CXX_VISIBILITY_PRESET hidden
                                               VISIBILITY_INLINES_HIDDEN ON)
# The dense Baum–Welch kernels once more for AVX2+FMA and for AVX-512, selected at run time from
# the CPU (src/kernels.h). Shared libraries with hidden visibility, so their Eigen instances stay
# apart from the baseline build's.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_library(pmon_hmm_avx2 SHARED src/kernels_avx2.cc)
  add_library(pmon_hmm_avx512 SHARED src/kernels_avx512.cc)
  foreach(lib pmon_hmm_avx2 pmon_hmm_avx512)
    set_target_properties(${lib} PROPERTIES CXX_VISIBILITY_PRESET hidden
                                            VISIBILITY_INLINES_HIDDEN ON)
    target_link_libraries(${lib} PRIVATE Eigen3::Eigen pmon::flags)
    target_link_libraries(pmon_hmm_core PUBLIC ${lib})
  endforeach()
  target_compile_options(pmon_hmm_avx2 PRIVATE -mavx2 -mfma)
  target_compile_options(pmon_hmm_avx512 PRIVATE -mavx2 -mfma -mavx512f -mavx512cd -mavx512bw
                                                 -mavx512dq -mavx512vl
                                                 # GCC 12 false positive inside Eigen's AVX-512 predux.
                                                 -Wno-maybe-uninitialized)
  target_compile_definitions(pmon_hmm_core PRIVATE PMON_HMM_HAVE_AVX2)
endif()
target_include_directories(pmon_hmm_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_hmm_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor pmon::framework Threads::Threads
  PRIVATE pmon::flags nlohmann_json::nlohmann_json)

pmon_add_plugin(pmon_hmm src/hmm_plugin.cc)
target_link_libraries(pmon_hmm PRIVATE pmon::hmm_core nlohmann_json::nlohmann_json)

if(PMON_BUILD_TESTS)
  pmon_add_test(hmm_test
    test/forward_backward_test.cc
    test/baum_welch_test.cc
    test/model_io_test.cc
    test/hmm_plugin_test.cc
    LIBS pmon::hmm_core pmon::framework nlohmann_json::nlohmann_json)
  target_compile_definitions(hmm_test PRIVATE
    PMON_HMM_PLUGIN_DIR="${PMON_PLUGIN_OUTPUT_DIRECTORY}"
    PMON_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../..")
  add_dependencies(hmm_test pmon_hmm)
  # `pmon hmm fit/score` through the real CLI binary (defined in tools/; resolved at generate time).
  pmon_add_test(hmm_cli_test test/hmm_cli_test.cc LIBS pmon::hmm_core)
  target_compile_definitions(hmm_cli_test PRIVATE PMON_CLI="$<TARGET_FILE:pmon>")
  add_dependencies(hmm_cli_test pmon)
endif()
