#!/usr/bin/env bash
# The README's test command: set up, build, and run the whole test suite with ctest.
# Usage: scripts/test.sh [--sanitize LIST [--binaries B1,B2,...]] [ctest args...]
#   --sanitize address,undefined   the whole suite under ASan+UBSan, built in build-address-undefined/
#   --sanitize thread              the threaded test binaries (servers, pipeline, streams, Baum-Welch's
#                                  threads, the DEC, child supervision) under TSan, built in build-thread/
#   --binaries B1,B2,...           with --sanitize: build only these targets (test binaries by their
#                                  pmon_add_test name; what they start comes with them) and run the
#                                  tests labelled with them (ctest -L). .ci/run uses it.
# Other arguments go to ctest (e.g. -R pattern).
set -euo pipefail
cd "$(dirname "$0")/.."

sanitize=""
binaries=""
if [ "${1:-}" = "--sanitize" ]; then
  sanitize="${2:?--sanitize takes a list: address,undefined or thread}"
  shift 2
  if [ "${1:-}" = "--binaries" ]; then
    binaries="${2:?--binaries takes a comma-separated list of targets}"
    shift 2
  fi
fi

if [ -z "$sanitize" ]; then
  ./scripts/build.sh
  cd build
  exec ctest --output-on-failure -j "${PMON_JOBS:-$(nproc)}" --timeout 600 "$@"
fi

case "$sanitize" in
  address|undefined|address,undefined|undefined,address|thread) ;;
  *) echo "test.sh: --sanitize $sanitize: use address,undefined or thread" >&2; exit 2 ;;
esac
./scripts/install-deps.sh
dir="build-${sanitize//,/-}"
flags="-fsanitize=$sanitize -fno-omit-frame-pointer -fno-sanitize-recover=all"
if [ "$sanitize" = "thread" ]; then
  # Debian's libprotobuf is not built with TSan, and google/protobuf/map_field.h gives
  # MapFieldBase two more members when __SANITIZE_THREAD__ is defined: headers compiled with it
  # disagree with the library about every map field's layout (a map lookup on a parsed Struct
  # crashes; docs/sanitizers.md). Undefining the macro keeps pmon's code instrumented and the
  # headers' layout the library's; absl's TSan annotations go with it, as they do in the library.
  flags="$flags -U__SANITIZE_THREAD__"
fi
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
# -O1 -g1 (line tables): the optimisation the sanitizers' manuals recommend, stack traces with
# lines, and half the compile time of -O2 -g (measured: 18.5 s vs 34 s of CPU for
# framework/engine/src/config.cc under ASan+UBSan; 9.8 s in the Release build).
opt="-O1 -g1 -DNDEBUG"
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPMON_BUILD_BENCHMARKS=OFF "${launcher[@]}" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="$opt" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$opt" \
  -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=$sanitize" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=$sanitize" \
  -DCMAKE_MODULE_LINKER_FLAGS="-fsanitize=$sanitize" >/dev/null
if [ "$sanitize" = "thread" ] && [ -z "$binaries" ]; then
  # The binaries the threaded tests live in (and what they start), not the whole tree.
  binaries="framework_test,hmm_test,monitor_server_test,monitor_edge_test,monitor_hmm_test"
  binaries+=",monitor_slice_test,scorbot_test,scorbot_process_test,dec_test,demo_test,service_common_test"
fi
targets=()
select=()
if [ -n "$binaries" ]; then
  IFS=, read -r -a list <<< "$binaries"
  targets=(--target "${list[@]}")
  select=(-L "^($(IFS='|'; echo "${list[*]}"))\$")
fi
cmake --build "$dir" -j "${PMON_JOBS:-$(nproc)}" "${targets[@]}"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/scripts/tsan.supp"
cd "$dir"
exec ctest --output-on-failure -j "${PMON_JOBS:-$(nproc)}" --timeout 1200 "${select[@]}" "$@"
