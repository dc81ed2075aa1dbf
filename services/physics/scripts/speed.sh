#!/usr/bin/env bash
# Times examples/speed.rs from the outside (the crate reads no clock) and
# prints steps/s and the real-time factor.
# usage: scripts/speed.sh [REPEATS]   (CARGO_TARGET_DIR honoured)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --example speed -q
bin="${CARGO_TARGET_DIR:-target}/release/examples/speed"
t0=$(date +%s%N)
out=$("$bin" "${1:-20}")
t1=$(date +%s%N)
echo "$out"
steps=$(sed -E 's/.*steps=([0-9]+).*/\1/' <<<"$out")
sim_s=$(sed -E 's/.*sim_s=([0-9.]+).*/\1/' <<<"$out")
awk -v n="$steps" -v s="$sim_s" -v ns="$((t1 - t0))" 'BEGIN {
  w = ns / 1e9;
  printf "wall_s=%.3f steps_per_s=%.0f real_time_factor=%.0fx ns_per_step=%.0f\n", w, n / w, s / w, ns / n
}'
