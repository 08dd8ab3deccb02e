#!/usr/bin/env bash
# The main job: set up, run the default soil-layer scenario for the shipped
# parameter sets (weak, medium, strong: -var preset NAME of inputs/soil_layer.in),
# post-process them, and leave the figures and the report in one output folder,
# whose path is printed at the end.
#
#   bash scripts/main.sh [OUTPUT_FOLDER]
#
# Default folder: output/soil-layer-presets-<flavor>-<deck hash> (git-ignored). Run
# again, it resumes: finished runs are kept, only the report is redrawn; a changed
# deck gets a new folder. Environment: LJBREAK_MAIN_FLAVOR=current|debian (which
# LAMMPS build runs it, default current), LJBREAK_MAIN_SIZE (the deck's size,
# default "default"), LJBREAK_MAIN_JOBS (runs at a time, default: the cores).
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"

bash scripts/setup.sh

flavor=${LJBREAK_MAIN_FLAVOR:-current}
size=${LJBREAK_MAIN_SIZE:-default}
deck=inputs/soil_layer.in
hash=$(sha256sum "$deck" | cut -c1-8)
out=${1:-$repo/output/soil-layer-presets-$flavor-$hash}
jobs=()
[[ -n ${LJBREAK_MAIN_JOBS:-} ]] && jobs=(-j "$LJBREAK_MAIN_JOBS")

echo "[main] $flavor LAMMPS, size $size, presets weak medium strong -> $out"
start=$SECONDS
rc=0
scripts/with-lammps "$flavor" python -m ljbreak presets "$out" --size "$size" "${jobs[@]}" || rc=$?
echo "[main] done in $((SECONDS - start)) s (exit status $rc)"
if [[ -f $out/report.html ]]; then
    echo "[main] figures and report: $out"
    echo "[main]   $out/report.html"
    echo "[main]   $out/report.md"
    echo "[main]   $out/results.csv"
fi
exit "$rc"
