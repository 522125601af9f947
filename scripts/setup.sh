#!/usr/bin/env bash
# Installs the Debian packages the build and the tests need (only what is missing).
# Run as root or with sudo available. Safe to run again.
set -euo pipefail
PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev coinor-libipopt-dev libcli11-dev nlohmann-json3-dev libssl-dev
  libgtest-dev libbenchmark-dev
  libfast-float-dev zlib1g-dev libzstd-dev  # CSV reader: number parsing, .csv.gz and .csv.zst logs
  libfastrtps-dev libfastcdr-dev  # the PX4 uXRCE-DDS link (Fast-DDS 2.9; float_px4)
  gnuplot-nox chromium fonts-dejavu-core  # reports: plotting engine; headless browser and fonts for the report tests
)
if [ "${FLOAT_EXTRA_PACKAGES:-}" != "" ]; then
  read -r -a extra <<<"$FLOAT_EXTRA_PACKAGES"
  PACKAGES+=("${extra[@]}")
fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
