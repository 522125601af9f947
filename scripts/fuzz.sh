#!/usr/bin/env bash
# Builds the libFuzzer harnesses (fuzz/) with clang in build-fuzz/ and runs each for a bounded
# time from the seed corpus in fuzz/corpus/ (copied to build-fuzz/corpus/, which collects the
# inputs the fuzzer finds; the committed seeds are not modified).
#   FUZZ_SECONDS   seconds per harness (default 30)
#   FUZZ_TARGETS   space-separated subset (default: all)
# Exit status: 0 when no harness crashed; crash inputs are left in build-fuzz/crashes/.
set -euo pipefail
cd "$(dirname "$0")/.."
FUZZ_SECONDS="${FUZZ_SECONDS:-30}"
# Default: every harness in fuzz/ (fuzz/<name>_fuzz.cc).
FUZZ_TARGETS="${FUZZ_TARGETS:-$(cd fuzz && ls *_fuzz.cc | sed 's/_fuzz\.cc$//' | xargs)}"
# clang and its sanitizer/libFuzzer runtime (Debian 12: clang 14).
FLOAT_EXTRA_PACKAGES="clang libclang-rt-14-dev ${FLOAT_EXTRA_PACKAGES:-}" ./scripts/setup.sh
# -g1: line tables are all the crash reports need, and the build is faster than with -g.
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
  -DCMAKE_CXX_COMPILER=clang++ \
  -DFLOAT_FUZZ=ON -DFLOAT_TESTS=OFF -DFLOAT_BENCH=OFF >/dev/null
targets=()
for t in $FUZZ_TARGETS; do targets+=("fuzz_$t"); done
cmake --build build-fuzz -j"$(nproc)" --target "${targets[@]}"
mkdir -p build-fuzz/crashes
status=0
for t in $FUZZ_TARGETS; do
  corpus="build-fuzz/corpus/$t"
  mkdir -p "$corpus"
  cp -n fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null || true
  rm -f "$corpus"/README
  case "$t" in
    model_file) cp -n data/model.json "$corpus"/ ;;
    csv_table | csv_stream) head -c 4000 data/bench_log.csv >"$corpus"/bench_log_head.csv ;;
    vehicle_params) cp -n data/vehicle.json "$corpus"/ ;;
  esac
  echo "fuzz: $t for ${FUZZ_SECONDS}s"
  if ! ASAN_OPTIONS="detect_leaks=1" UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
      build-fuzz/bin/fuzz_"$t" -max_total_time="$FUZZ_SECONDS" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix="build-fuzz/crashes/$t-" -print_final_stats=1 "$corpus" 2>build-fuzz/fuzz_"$t".log; then
    echo "fuzz: $t FAILED (see build-fuzz/fuzz_$t.log and build-fuzz/crashes/)"
    tail -40 build-fuzz/fuzz_"$t".log
    status=1
  else
    grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" build-fuzz/fuzz_"$t".log | tr '\n' ' '
    echo
  fi
done
exit $status
