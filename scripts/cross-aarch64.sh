#!/usr/bin/env bash
# Cross-builds the vehicle binary float-runtime for aarch64 (e.g. the Jetson companion
# computer) with Debian multiarch, and smoke-runs it under qemu-user (--help, then a 3 s hover on
# the in-process simulator link), so the vehicle build is known to build and fly. The DDS link is
# not exercised under qemu: with qemu-user 7.2 the emulated runtime binds its loopback sockets but
# never discovers a native peer (seen with `qemu-aarch64 -strace`; not pursued further).
# Runtime-only configuration (-DFLOAT_RUNTIME_ONLY=ON): no Ceres, no OpenSSL, no gnuplot, no tests. Slow (a full compile); kept out of CI.
#   Needs root (or sudo) to install: g++-aarch64-linux-gnu, qemu-user, the arch-independent
#   headers (libeigen3-dev, nlohmann-json3-dev, libcli11-dev, libfast-float-dev) and the arm64
#   libraries (zlib, zstd, Fast-DDS). No Ipopt: coinor-libipopt-dev is not multiarch (its arm64
#   package would remove the native one), and the vehicle flies the fast allocator.
#   Output: build-aarch64/bin/float-runtime (ELF aarch64).
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  $SUDO dpkg --add-architecture arm64
  $SUDO apt-get update -qq
fi
need=(g++-aarch64-linux-gnu qemu-user cmake pkg-config libeigen3-dev nlohmann-json3-dev libcli11-dev libfast-float-dev
      libc6:arm64 zlib1g-dev:arm64 libzstd-dev:arm64 libfastrtps-dev:arm64 libfastcdr-dev:arm64)
missing=()
for p in "${need[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
mkdir -p build-aarch64
cat >build-aarch64/toolchain.cmake <<'TC'
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
# Target libraries from the multiarch tree; headers-only packages (Eigen, JSON, CLI11) and
# their CMake configs from /usr/share.
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu /usr/lib/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig)
TC
cmake -S . -B build-aarch64 -DCMAKE_BUILD_TYPE=Release -DFLOAT_RUNTIME_ONLY=ON -DFLOAT_WITH_IPOPT=OFF \
  -DCMAKE_TOOLCHAIN_FILE="$PWD/build-aarch64/toolchain.cmake" >/dev/null
cmake --build build-aarch64 -j"$(nproc)" --target float-runtime
file build-aarch64/bin/float-runtime 2>/dev/null || true
# The sysroot for qemu is / (the multiarch arm64 libc the arm64 libraries above pull in), not
# the cross toolchain's /usr/aarch64-linux-gnu: with that one, qemu-user 7.2 hangs in the first
# pthread_create (checked with a three-line std::thread program).
QEMU="qemu-aarch64 -L /"
echo "cross-aarch64: smoke run under qemu-aarch64: --help"
$QEMU build-aarch64/bin/float-runtime --help | head -3
# A real flight, not only --help: 3 s of hover on the in-process simulator (controller, L1,
# allocator, loop, log writer thread, summary), which must end in status "success".
echo "cross-aarch64: smoke flight under qemu-aarch64: long-hover on the in-process simulator"
smoke=$(mktemp -d)
trap 'rm -rf "$smoke"' EXIT
$QEMU build-aarch64/bin/float-runtime --model data/model.json --params data/vehicle.json \
  --reference long-hover --link sim --duration 3 --log "$smoke/flight.csv" --json "$smoke/summary.json"
grep -q '"status": *"success"' "$smoke/summary.json" || { echo "cross-aarch64: smoke flight failed"; cat "$smoke/summary.json"; exit 1; }
echo "cross-aarch64: ok (build-aarch64/bin/float-runtime; $(($(wc -l <"$smoke/flight.csv") - 1)) log rows)"
