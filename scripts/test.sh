#!/usr/bin/env bash
# Sets up, builds the Release tree build/ (the one ./scripts/run-example.sh makes, tests in the
# same tree) and runs the whole test suite with CTest. Arguments go to ctest (e.g. -R sitl_).
# In this optimised build the SITL end-to-end comparisons with the in-process run are asserted.
# The same suite under AddressSanitizer + UndefinedBehaviorSanitizer: scripts/test-sanitizers.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DFLOAT_TESTS=ON -DFLOAT_BENCH=ON >/dev/null
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)" "$@"
