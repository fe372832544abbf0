#!/usr/bin/env bash
# Measure what the generator can do: wall time and peak memory (max RSS, /usr/bin/time -v)
# of `kanegen-codegen --example generate` for growing mode counts, per order.
#
#   benches/limits.sh ORDER FAMILY NX NY [STRETCH_X_NX STRETCH_Y_NX]
#
# Prints one line: order family counts seconds peak_MiB status. Each run is capped at
# 120 s (timeout) and 6 GiB of address space; docs/limits.md quotes the results.
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
gen="$root/target/release/examples/generate"
[ -x "$gen" ] || cargo build --release -q -p kanegen-codegen --example generate
work="$root/target/limits"
mkdir -p "$work"
order=$1; family=$2; nx=$3; ny=$4; sx=${5:-0}; sy=${6:-0}
name="lim_${order}_${family}_${nx}_${ny}_${sx}_${sy}"
toml="$work/$name.toml"
{
  echo "order = \"$order\""
  echo '[hub]'
  echo 'motion = "free"'
  echo 'inertia = 500.0'
  echo '[plate]'
  echo 'length = 4.0'
  echo 'width = 1.5'
  echo 'thickness = 0.003'
  echo 'youngs_modulus = 7.0e10'
  echo 'poisson_ratio = 0.3'
  echo 'areal_density = 8.1'
  echo '[modes]'
  echo "$family = [$nx, $ny]"
  [ "$sx" != 0 ] && echo "stretch_x = [$sx, 2]"
  [ "$sy" != 0 ] && echo "stretch_y = [$sy, 2]"
} > "$toml"
log="$work/$name.time"
( ulimit -v $((6 * 1024 * 1024)); /usr/bin/time -v timeout 120 "$gen" "$toml" "$work/$name.rs" ) 2> "$log" >/dev/null
rc=$?
secs=$(awk -F': ' '/Elapsed \(wall clock\)/ {n=split($2,a,":"); s=0; for(i=1;i<=n;i++) s=s*60+a[i]; print s}' "$log")
kib=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$log")
status=ok; [ $rc -eq 124 ] && status=timeout; [ $rc -ne 0 ] && [ $rc -ne 124 ] && status="fail($rc)"
printf '%s %s [%s,%s] sx=%s sy=%s %ss %sMiB %s\n' "$order" "$family" "$nx" "$ny" "$sx" "$sy" "${secs:-?}" "$(( ${kib:-0} / 1024 ))" "$status"
