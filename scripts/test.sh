#!/usr/bin/env bash
# The test command: set-up (packages, Release build), then the whole GoogleTest suite via ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
cd build
ctest --output-on-failure -j "$(nproc)" --timeout 600
