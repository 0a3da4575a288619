#!/usr/bin/env bash
# Installs what grains needs from Debian packages (when missing) and builds it (Release).
# Usage: scripts/setup.sh [build-dir]     (default: build)
#        scripts/setup.sh --slurm [build-dir]   (also SLURM, munge, slurmdbd and MariaDB, for
#                                               scripts/slurm_test.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
PACKAGES="build-essential cmake libeigen3-dev nlohmann-json3-dev libsqlite3-dev sqlite3 libssl-dev libgtest-dev libcli11-dev libvalijson-dev gnuplot-nox xz-utils"
if [ "${1:-}" = "--slurm" ]; then
  PACKAGES="$PACKAGES slurm-wlm munge slurmdbd mariadb-server"
  shift
fi
BUILD_DIR=${1:-build}

missing=""
for p in $PACKAGES; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "[setup] installing:$missing"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  # No service may start from its package's scripts (mariadb-server, slurmdbd, munge): the tests
  # start their own private daemons and stop what they started. Debian's policy-rc.d hook does
  # that where the machine has none.
  policy=""
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    policy=/usr/sbin/policy-rc.d
    printf '#!/bin/sh\nexit 101\n' | $SUDO tee "$policy" > /dev/null && $SUDO chmod 755 "$policy"
  fi
  rc=0
  $SUDO apt-get install -y -qq $missing || rc=$?
  if [ -n "$policy" ]; then $SUDO rm -f "$policy"; fi
  [ $rc = 0 ] || exit $rc
fi

echo "[setup] building in $BUILD_DIR"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release > "$BUILD_DIR.cmake.log" 2>&1 || { cat "$BUILD_DIR.cmake.log"; exit 1; }
cmake --build "$BUILD_DIR" -j "$(nproc)"
