#!/usr/bin/env bash
# Sets up, builds (Release, build/bin) and runs the main job on the shipped example data:
# fit the simulated bench log in data/ and print the model's quality table.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DFLOAT_TESTS=OFF >/dev/null
cmake --build build -j"$(nproc)"
build/bin/float-ident fit data/bench_log.csv -o build/model.json
