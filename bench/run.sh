#!/usr/bin/env bash
# Benchmark lj/break on both LAMMPS builds and combine the results.
#
#   bench/run.sh [--quick] [--repeats N] [--out DIR] [other bench_pair.py options]
#
# Runs bench/bench_pair.py once per build (debian, then current), each inside
# scripts/with-lammps FLAVOR, writing DIR/results-FLAVOR.{json,md} and its own
# verdict DIR/check-FLAVOR.json (default DIR = build/bench), then
# DIR/results.{md,json} with both. Exits non-zero if a build's run had failures
# or numbers out of their range (the combined report is still written).
set -uo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"

out=build/bench
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
    case ${args[i]} in
        --out) out=${args[i+1]:-$out} ;;
        --out=*) out=${args[i]#--out=} ;;
    esac
done
mkdir -p "$out"

rc=0
jsons=()
for flavor in debian current; do
    echo "[run.sh] $flavor: python bench/bench_pair.py ${args[*]}"
    rm -f "$out/results-$flavor.json"
    scripts/with-lammps "$flavor" python bench/bench_pair.py --out "$out" "${args[@]}" || rc=1
    [[ -f $out/results-$flavor.json ]] && jsons+=("$out/results-$flavor.json")
done
if ((${#jsons[@]})); then
    .venv/current/bin/python bench/bench_pair.py --combine "${jsons[@]}" --out "$out" > /dev/null || rc=1
    echo "[run.sh] combined results: $out/results.md, $out/results.json"
else
    echo "[run.sh] no results" >&2
    rc=1
fi
exit $rc
