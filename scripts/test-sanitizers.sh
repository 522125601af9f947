#!/usr/bin/env bash
# Sets up, builds the whole test suite with AddressSanitizer + UndefinedBehaviorSanitizer
# (build-test/) and runs it with CTest. Arguments go to ctest. .ci/run runs it after
# scripts/test.sh; it takes about twice as long as the Release suite.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
# -O1 -g1: what the sanitizers' own documentation recommends (line tables suffice for their stack
# traces); it compiles several times faster than -O2 -g (the Ceres-heavy files most).
cmake -S . -B build-test -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DFLOAT_SANITIZE=ON -DFLOAT_TESTS=ON -DFLOAT_BENCH=OFF >/dev/null
cmake --build build-test -j"$(nproc)"
# new_delete_type_mismatch=0: Fast-DDS 2.9 (Debian's libfastrtps) deletes its RTPSWriter through
# a base of another size inside the library; everything else of ASan stays on.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:new_delete_type_mismatch=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir build-test --output-on-failure -j"$(nproc)" "$@"
