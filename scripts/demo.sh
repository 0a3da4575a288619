#!/usr/bin/env bash
# The main job: set-up, then a run of the shipped example scene (fixed volume, N = 2000,
# phi = 0.58, shear rate 1e-3). Results go to runs/example/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
build/app/grains run examples/fixed_volume_phi058.json --out runs/example
