# Every dependency comes from a Debian 12 package (scripts/install-deps.sh installs them).
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(Protobuf REQUIRED)
find_package(gRPC REQUIRED)
# libcrypto: the throwaway CA of pmon demo, the load bench and the security tests.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(absl REQUIRED)
# zlib's crc32: the checksum of model blobs and of every .pmds record (framework/sdk model_blob).
find_package(ZLIB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
# Metrics: prometheus-cpp's core (registry, text format) served by civetweb (services/common).
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(civetweb CONFIG REQUIRED)
find_package(mujoco REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(NETTLE REQUIRED IMPORTED_TARGET nettle)
# elfutils' libelf: the plugin loader checks a library file before dlopen (framework/engine).
pkg_check_modules(LIBELF REQUIRED IMPORTED_TARGET libelf)
# libseccomp: the plugin host's system-call filter (services/plugin_host/src/syscall_filter.h).
pkg_check_modules(LIBSECCOMP REQUIRED IMPORTED_TARGET libseccomp)
# FFTW's thread-safe planner switch (report/: spectrograms plan beside the feature stages).
find_library(FFTW3_THREADS_LIBRARY fftw3_threads REQUIRED)
if(PMON_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(PMON_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
