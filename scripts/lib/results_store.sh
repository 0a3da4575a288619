# Sourced by scripts/fig*_small.sh: the set-up they share. Usage (from the repository root):
#   source scripts/lib/results_store.sh NAME "$@"
# sets G (the grains binary, built if needed), DB (results/NAME.sqlite, unpacked from the
# committed results/NAME.sqlite.xz when missing), OUT (results/NAME) and run (0 with --no-run),
# and defines pack_store (checkpoint, vacuum and xz the store after a run).
name="$1"
shift
run=1
[ "${1:-}" = "--no-run" ] && run=0
scripts/setup.sh build >/dev/null
G=build/app/grains
DB="results/$name.sqlite"
OUT="results/$name"
if [ ! -f "$DB" ] && [ -f "$DB.xz" ]; then xz -dkc "$DB.xz" > "$DB"; fi
pack_store() {
  sqlite3 "$DB" "PRAGMA wal_checkpoint(TRUNCATE); VACUUM;"
  xz -9 -kfc "$DB" > "$DB.xz"
}
