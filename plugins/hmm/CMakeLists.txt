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
  PUBLIC Eigen3::Eigen absl::status absl::statusor pmon::sdk Threads::Threads
  PRIVATE pmon::flags nlohmann_json::nlohmann_json)

pmon_add_plugin(pmon_hmm src/hmm_plugin.cc)
pmon_plugin_options(pmon_hmm src/hmm_options.proto)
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
  # The numerics tests again with the kernels capped at AVX2+FMA and at the baseline ISA (the
  # default run above uses the best the CPU has), so every kernel build is exercised.
  foreach(isa avx2 baseline)
    add_test(NAME hmm_test_isa_${isa}
      COMMAND hmm_test --gtest_filter=ForwardBackward*:BaumWelch*:ModelIo*
      WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
    set_tests_properties(hmm_test_isa_${isa} PROPERTIES ENVIRONMENT "PMON_HMM_ISA=${isa}")
  endforeach()
  # `pmon hmm fit/score` through the real CLI binary (defined in tools/; resolved at generate time).
  pmon_add_test(hmm_cli_test test/hmm_cli_test.cc LIBS pmon::hmm_core)
  target_compile_definitions(hmm_cli_test PRIVATE PMON_CLI="$<TARGET_FILE:pmon>")
  add_dependencies(hmm_cli_test pmon)
endif()

# `pmon hmm anytime` end to end on two tiny simulated e4/e5 sets (4 examples per event, seeds 101
# and 303) made by `pmon simulate` as a ctest fixture. Deferred to the end of the top-level
# directory, because sim/ (pmon_sim, needed by `pmon simulate`) is added after plugins/.
function(pmon_hmm_anytime_tests)
  if(NOT (PMON_BUILD_TESTS AND TARGET pmon_sim AND TARGET pmon))
    return()
  endif()
  set(data ${CMAKE_BINARY_DIR}/hmm_anytime_data)
  file(MAKE_DIRECTORY ${data})
  foreach(seed 101 303)
    add_test(NAME hmm_anytime_data_${seed}
      COMMAND $<TARGET_FILE:pmon> simulate --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
              --events e4,e5 --examples-per-event 4 --seed ${seed} --quiet
              --out ${data}/s${seed}.pmds)
    set_tests_properties(hmm_anytime_data_${seed} PROPERTIES FIXTURES_SETUP hmm_anytime_data)
  endforeach()
  # One point per feature frame t = 1 … 4, each over the 8 test windows (keys in JSON order).
  add_test(NAME hmm_cli_anytime_json
    COMMAND $<TARGET_FILE:pmon> hmm anytime --train ${data}/s101.pmds --test ${data}/s303.pmds
            --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
            --plugin-dir ${PMON_PLUGIN_OUTPUT_DIRECTORY} --json)
  set(point "\\{\"accuracy\":[0-9.e+-]+,\"correct\":[0-8],\"mean_confidence\":[0-9.e+-]+,\"mean_recognize_cpu_us\":[0-9.e+-]+,\"n\":8,\"t\":")
  set_tests_properties(hmm_cli_anytime_json PROPERTIES FIXTURES_REQUIRED hmm_anytime_data
    PASS_REGULAR_EXPRESSION "\"points\":\\[${point}1\\},${point}2\\},${point}3\\},${point}4\\}\\]"
    FAIL_REGULAR_EXPRESSION "pmon hmm anytime:")
  add_test(NAME hmm_cli_anytime_missing_file
    COMMAND $<TARGET_FILE:pmon> hmm anytime --train ${data}/absent.pmds --test ${data}/s303.pmds
            --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto)
  set_tests_properties(hmm_cli_anytime_missing_file PROPERTIES
    PASS_REGULAR_EXPRESSION "pmon hmm anytime: [^\n]*absent.pmds")
endfunction()
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL pmon_hmm_anytime_tests)
