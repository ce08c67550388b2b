#!/usr/bin/env bash
# Builds every libFuzzer target (fuzz/) with clang, ASan and UBSan into build-fuzz/, then runs each
# for SECONDS (default 60) from its seed corpus in fuzz/corpus/<target>/. New inputs go to
# build-fuzz/corpus/<target>/ (the repo's corpus is never written); a crash leaves its input in
# build-fuzz/crashes/ and makes this script exit 1.
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
# With PMON_FUZZ_RUNS=N each target instead runs N inputs from a fixed seed (-seed=1; SECONDS stays
# the time cap): the same inputs on every machine, which is what CI runs, so a green CI is
# reproducible (it also empties build-fuzz/corpus/<target>/ first). Note that SECONDS still caps the
# run, so a slower machine runs a prefix of the same input sequence. Without it each run is
# time-bounded and randomly seeded (longer runs on demand).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
./scripts/install-deps.sh
jobs="${PMON_JOBS:-$(nproc)}"
san="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
# -O1 and line tables, as OSS-Fuzz builds: half the compile time of -O2 -g, lines in reports.
opt="-O1 -gline-tables-only -DNDEBUG"
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPMON_BUILD_FUZZERS=ON -DPMON_BUILD_BENCHMARKS=OFF "${launcher[@]}" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="$opt" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$opt" \
  -DCMAKE_C_FLAGS="$san" -DCMAKE_CXX_FLAGS="$san" >/dev/null
cmake --build build-fuzz -j "$jobs" --target pmon_fuzzers

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  mapfile -t targets < <(ls fuzz/corpus)
fi
mkdir -p build-fuzz/crashes
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
failed=()
for t in "${targets[@]}"; do
  work="build-fuzz/corpus/$t"
  bound=()
  if [ -n "${PMON_FUZZ_RUNS:-}" ]; then
    # Reproducible mode starts from the repo's corpus alone: inputs grown by earlier local runs
    # would make this machine fuzz a different path from a clean CI clone.
    bound=(-runs="$PMON_FUZZ_RUNS" -seed=1)
    rm -rf "$work"
  fi
  mkdir -p "$work"
  echo "fuzz: $t for ${seconds}s"
  if ! "build-fuzz/bin/$t" -max_total_time="$seconds" "${bound[@]}" -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix="build-fuzz/crashes/$t-" -print_final_stats=1 \
      "$work" "fuzz/corpus/$t" > "build-fuzz/$t.log" 2>&1; then
    failed+=("$t")
    tail -40 "build-fuzz/$t.log"
  fi
  grep -E "stat::number_of_executed_units|Done [0-9]+ runs" "build-fuzz/$t.log" | tail -1 || true
done
passed=$(( ${#targets[@]} - ${#failed[@]} ))
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]} (inputs in build-fuzz/crashes/)"
  echo "fuzz: ${passed} passed, ${#failed[@]} failed"
  exit 1
fi
echo "fuzz: ${#targets[@]} targets for ${seconds}s each, no crash"
echo "fuzz: ${passed} passed, 0 failed"
