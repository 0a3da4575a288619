#!/usr/bin/env bash
# The paper's Fig. 1-3 analyses at small scale (docs/analysis.md, results/README.md):
# runs campaigns/fig1_small.json and campaigns/fig1_small_fixed_volume.json into
# results/fig1_small.sqlite (resuming: finished jobs are skipped; 1.2 job-hours, 45 min on 2 cores from
# scratch), then writes the analysis tables and the figures under results/fig1_small/.
# With --no-run it only analyses and draws from the store as it is. The store is committed
# compressed (results/fig1_small.sqlite.xz, 1 MB): it is unpacked when results/fig1_small.sqlite
# is missing, and packed again after a run.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib/results_store.sh fig1_small "$@"
if [ "$run" = 1 ]; then
  $G campaign run campaigns/fig1_small.json
  $G campaign run campaigns/fig1_small_fixed_volume.json
  pack_store
fi
mkdir -p "$OUT/figs"
$G campaign status "$DB" > "$OUT/status.txt"
$G analyse "$DB" > "$OUT/analysis.txt"
$G analyse "$DB" --format json > "$OUT/analysis.json"
# Fig. 1a-d: mu(I), phi(I) per Sigma_yy with the sign windows; the lines of fixed shear rate.
$G plot "$DB" --campaign fig1_small --figure mu_I --out "$OUT/figs/mu_I.png"
$G plot "$DB" --campaign fig1_small --figure phi_I --out "$OUT/figs/phi_I.png"
$G plot "$DB" --campaign fig1_small --figure fixed_rate --out "$OUT/figs/fixed_rate.png"
# Fig. 1g,h: fixed-volume flow curves reconstructed at the phi of the direct runs.
$G plot "$DB" --figure flow_curves --phi 0.553,0.575,0.59 --out "$OUT/figs/flow_curves.png"
# Fig. 1e,f: P(Sigma_xy) and Sigma_xy(strain) at gdot_d = 1e-4 around the switching point.
$G plot "$DB" --figure histograms --shear-rate 1e-4 --out "$OUT/figs/histograms.png"
$G plot "$DB" --figure timeseries --shear-rate 1e-4 --out "$OUT/figs/timeseries.png"
# Figs. 2a, 3a: space-time maps of local I (y slabs) and local Sigma_xy (z slabs).
$G plot "$DB" --figure spacetime --axis y --out "$OUT/figs/spacetime_y.png"
$G plot "$DB" --figure spacetime --axis z --out "$OUT/figs/spacetime_z.png"
echo "tables: $OUT/analysis.txt, $OUT/analysis.json; figures: $OUT/figs/"
