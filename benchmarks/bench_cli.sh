#!/usr/bin/env bash
# End-to-end cost of the MCAP log on `dlcc run` (figures included), alternating with and without it.
# usage: bash benchmarks/bench_cli.sh [CASE] [REPEATS]
set -euo pipefail
case=${1:-case1}; n=${2:-7}; out=$(mktemp -d)
for i in $(seq "$n"); do
  for mode in log nolog; do
    extra=(); [ "$mode" = nolog ] && extra=(--no-log)
    s=$(date +%s.%N); dlcc run "$case" --out "$out/$mode" "${extra[@]}" > /dev/null; e=$(date +%s.%N)
    echo "$mode $(echo "$e - $s" | bc)"
  done
done | sort | awk '{t[$1]=t[$1]" "$2} END {for (m in t) print m ":" t[m]}'
rm -rf "$out"
