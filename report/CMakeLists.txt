# pmon::report — a small SVG plotting library (line plots with several series, markers and point
# labels, small multiples, heat maps / spectrograms / confusion matrices, log axes) for the realism
# pictures and the evaluation reports. The spectrogram's FFT is FFTW's.
add_library(pmon_report STATIC src/plot.cc src/spectrogram.cc src/ticks.cc)
add_library(pmon::report ALIAS pmon_report)
target_include_directories(pmon_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_report PUBLIC absl::status
  PRIVATE pmon::flags ${FFTW3_THREADS_LIBRARY} PkgConfig::FFTW3)

if(PMON_BUILD_TESTS)
  pmon_add_test(report_test test/plot_test.cc test/ticks_test.cc LIBS pmon::report)
endif()
