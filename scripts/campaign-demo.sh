#!/usr/bin/env bash
# The campaign demo: set-up (packages, Release build), then the default campaign
# (campaigns/default.json: mu(I) and phi(I) at one normal stress, 4 shear rates x 3 seeds,
# about three minutes on 2 idle cores) and its table of ensemble averages with error bars.
# Running it again resumes: done jobs are skipped, interrupted ones continue.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
status=0
build/app/grains campaign run campaigns/default.json || status=$?
if [ "$status" -ne 0 ]; then
  echo "[demo] the campaign stopped with status $status; run scripts/campaign-demo.sh again to resume" >&2
  build/app/grains campaign status campaigns/default.json >&2 || true
  exit "$status"
fi
echo
echo "mu(I) and phi(I) at Sigma_yy = 1e-3 (mean over seeds +- standard error: the larger of the scatter across realisations and the runs' own errors):"
build/app/grains query results/default.sqlite --ensemble --columns sigma_yy,shear_rate,n,I,mu,phi,z
