#!/usr/bin/env bash
# Sets up, builds the tools (Release, build/bin: float-ident, float-sim, float-runtime, what the
# README's tour uses) and runs the main job on the shipped example data: fit the simulated bench
# log in data/ and print the model's quality table. The tree is the one scripts/test.sh builds
# the tests in, so that reuses everything built here.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DFLOAT_TESTS=ON -DFLOAT_BENCH=ON >/dev/null
cmake --build build -j"$(nproc)" --target float-ident float-sim float-runtime
build/bin/float-ident fit data/bench_log.csv -o build/model.json
