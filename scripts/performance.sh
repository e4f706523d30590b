#!/usr/bin/env bash
# Regenerates docs/performance.md: the scaling table (`isph bench` at about 10 k, 100 k and 1 M
# particles, by stage, Jacobi and both AMG hierarchies, 1 and 2 threads) and the side-by-side comparison with the
# peers on the same 2D dam break (1 m x 2 m column in a 4 m tank, 0.5 s, 2 threads), isph run
# before and after each peer so that the ratios come from one stretch of machine time.
#
#   bash scripts/performance.sh          # everything (about 35 min on 2 cores; PySPH at dx = 0.01 m
#                                        # alone takes about 6 min)
#   QUICK=1 bash scripts/performance.sh  # scaling at 10 k and 100 k only, peers at dx = 0.02 m
#   PEERS_ONLY=1 bash scripts/performance.sh  # the peer comparison only; keeps the scaling rows in $OUT
#   FINE=1 bash scripts/performance.sh   # also dx = 0.005 m (about 80 k particles): isph before and
#                                        # after DFSPH and IISPH, about 25 min more; PySPH's SISPH
#                                        # (about 30 min there) and the isph variants are not run
#
# The peers must be installed first (once):
#   bash ../shared/peers/splishsplash/run.sh install
#   bash ../shared/peers/pysph/run.sh install
# Every run first waits (up to WAIT_S = 120 s) for the machine to be 85 % idle and records the
# idle share it saw; results go to $OUT (default target/performance) as JSON lines, and the
# table to docs/performance.md.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PEERS=${PEERS:-$ROOT/../shared/peers}
OUT=${OUT:-$ROOT/target/performance}
QUICK=${QUICK:-0}
FINE=${FINE:-0}
mkdir -p "$OUT"
PEERS_ONLY=${PEERS_ONLY:-0}
if [ "$PEERS_ONLY" = 1 ]; then
  # Keep the scaling rows of the last full run; only the peer comparison is run again.
  touch "$OUT/isph.jsonl"
  grep -v '"tag":"peer_' "$OUT/isph.jsonl" > "$OUT/isph.jsonl.keep" || true
  mv "$OUT/isph.jsonl.keep" "$OUT/isph.jsonl"
else
  : > "$OUT/isph.jsonl"
fi
rm -f "$OUT/peers/splishsplash/results.jsonl" "$OUT/peers/pysph/results.jsonl"
cargo build --release --manifest-path "$ROOT/Cargo.toml"
ISPH="$ROOT/target/release/isph"

# bench TAG THREADS ARGS...: one `isph bench`, its JSON line tagged and appended.
bench() {
  local tag=$1 threads=$2
  shift 2
  local idle
  idle=$("$PEERS/wait_idle.sh" 85 "${WAIT_S:-120}")
  echo "== isph $tag (machine idle before start: ${idle}%)"
  "$ISPH" --threads "$threads" bench "$@" > "$OUT/$tag.txt"
  tail -n 1 "$OUT/$tag.txt" | sed "s/^{/{\"tag\":\"$tag\",\"idle_before_pct\":$idle,/" >> "$OUT/isph.jsonl"
}

# 1. Scaling: N:steps:runs, steps timed after 3 warm-up steps. A 20-step run at 10 k particles
# takes half a second and its wall time scattered by 1.5x between runs on this machine (2-thread
# 16.8 / 24.9 ms a step in two runs back to back): such rows are run several times and the table
# keeps the fastest (the iterations are the same in every run).
SIZES="10000:20:5 100000:10:2"
[ "$QUICK" = 1 ] || SIZES="$SIZES 1000000:3:1"
[ "$PEERS_ONLY" = 1 ] && SIZES=""
for size in $SIZES; do
  IFS=: read -r n k runs <<< "$size"
  for pre in amg:10 amg-rs:10 jacobi; do
    # A Jacobi solve at 1 M particles takes thousands of iterations: not run.
    [ "$n" = 1000000 ] && [ "$pre" = jacobi ] && continue
    for run in $(seq "$runs"); do
      for t in 1 2; do
        bench "scale_n${n}_${pre/:/}_t${t}_r$run" "$t" --particles "$n" --steps "$k" --preconditioner "$pre"
      done
    done
  done
done

# 2. Peers, interleaved with isph (a = before, b = after), 2 threads, 0.5 s of the dam break.
DXS="0.02"
[ "$QUICK" = 1 ] || DXS="0.02 0.01"
# isph with AMG (the default) before and after the peers; with Jacobi once, at dx = 0.02 m only
# (at 0.01 m a Jacobi run takes about 10 minutes).
for dx in $DXS; do
  n=$(python3 -c "print(round(2.0 / $dx**2))")
  bench "peer_dx${dx}_a" 2 --particles "$n" --preconditioner amg:10
  env -u OUT THREADS=2 TRIES=1 CASES="dfsph:$dx:0:classic iisph:$dx:0:classic" PEERS_OUT="$OUT/peers" \
    bash "$PEERS/splishsplash/run.sh" bench "cmp"
  env -u OUT THREADS=2 TRIES=1 CASES="sisph:$dx" PEERS_OUT="$OUT/peers" bash "$PEERS/pysph/run.sh" bench "cmp"
  bench "peer_dx${dx}_b" 2 --particles "$n" --preconditioner amg:10
  # The same case at C_CFL = 0.2 (twice the default; docs/theory.md §8 and §10 measure it).
  sed 's/^\[time\]/[time]\ncfl = 0.2/' "$ROOT/cases/dam_break_peer_2d.toml" > "$OUT/peer_cfl02.toml"
  bench "peer_dx${dx}_cfl02" 2 "$OUT/peer_cfl02.toml" --particles "$n" --preconditioner amg:10
  # The Ruge–Stüben AMG of algebra_linear (the default before issue 5's own hierarchy).
  bench "peer_dx${dx}_rs" 2 --particles "$n" --preconditioner amg-rs:10
  [ "$dx" = 0.02 ] && bench "peer_dx${dx}_jacobi" 2 --particles "$n" --preconditioner jacobi
done
if [ "$FINE" = 1 ]; then
  dx=0.005
  n=$(python3 -c "print(round(2.0 / $dx**2))")
  bench "peer_dx${dx}_a" 2 --particles "$n" --preconditioner amg:10
  env -u OUT THREADS=2 TRIES=1 CASES="dfsph:$dx:0:classic iisph:$dx:0:classic" PEERS_OUT="$OUT/peers" \
    bash "$PEERS/splishsplash/run.sh" bench "cmp"
  bench "peer_dx${dx}_b" 2 --particles "$n" --preconditioner amg:10
fi

python3 "$ROOT/scripts/performance_table.py" "$OUT" > "$ROOT/docs/performance.md"
echo "wrote docs/performance.md"
