#!/usr/bin/env bash
# The paper's Fig. 4a,b (wet: mu(J), phi(J) at fixed Sigma_yy) at small scale (results/README.md):
# runs campaigns/fig4_small.json into results/fig4_small.sqlite (resuming: finished jobs are
# skipped; about 0.6 job-hours, 20 min on 2 cores from scratch), then writes the tables and the
# figures under results/fig4_small/. With --no-run it only analyses and draws from the store as
# it is. The store is committed compressed (results/fig4_small.sqlite.xz): it is unpacked when
# results/fig4_small.sqlite is missing, and packed again after a run.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib/results_store.sh fig4_small "$@"
if [ "$run" = 1 ]; then
  # Jobs that are stopped with a diagnosis (overlaps beyond half a radius) stay failed; the
  # status table lists them. A non-zero exit for them must not stop the analysis.
  $G campaign run campaigns/fig4_small.json || true
  pack_store
fi
mkdir -p "$OUT/figs"
$G campaign status "$DB" > "$OUT/status.txt" || true
$G query "$DB" --campaign fig4_small --ensemble --columns sigma_yy,shear_rate,J,St,mu,phi,z,n > "$OUT/ensemble.txt"
$G analyse "$DB" --campaign fig4_small --what slopes > "$OUT/analysis.txt"
$G analyse "$DB" --campaign fig4_small --what reconstruction >> "$OUT/analysis.txt"
$G plot "$DB" --campaign fig4_small --figure mu_J --out "$OUT/figs/mu_J.png"
$G plot "$DB" --campaign fig4_small --figure phi_J --out "$OUT/figs/phi_J.png"
$G plot "$DB" --campaign fig4_small --figure fixed_rate --out "$OUT/figs/fixed_rate.png"
echo "tables: $OUT/ensemble.txt, $OUT/analysis.txt; figures: $OUT/figs/"
