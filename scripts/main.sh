#!/usr/bin/env bash
# The main job: set up, run the default soil-layer scenario for the shipped
# parameter sets (weak, medium, strong: -var preset NAME of inputs/soil_layer.in),
# post-process them, and leave the figures and the report in one output folder,
# whose path is printed at the end.
#
#   bash scripts/main.sh [OUTPUT_FOLDER]
#
# Default folder: output/soil-layer-presets-<flavor>-<size>-<deck hash> (git-ignored),
# the hash the sweep's own (ljbreak deck-hash --short: soil_layer.in and every file it
# includes, first 8 hex digits). Run again, it continues the sweep: the runs that ended are
# kept, only the report is redrawn; another size, build or deck (an edited include too) gets its own
# folder. Environment (README, "The main job's settings"):
#   LJBREAK_MAIN_FLAVOR=current|debian   which LAMMPS build runs it (default current)
#   LJBREAK_MAIN_SIZE=small|default|large   the deck's size (default "default")
#   LJBREAK_MAIN_JOBS=J                  runs at a time (default: the cores)
#   LJBREAK_MAIN_SETUP=0                 skip scripts/setup.sh (already set up)
#   LJBREAK_MAIN_DRY_RUN=1               print the folder and the command, run nothing
#                                        (no setup: needs the build's venv)
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"

flavor=${LJBREAK_MAIN_FLAVOR:-current}
size=${LJBREAK_MAIN_SIZE:-default}
dry=${LJBREAK_MAIN_DRY_RUN:-0}
if [[ $dry == 1 ]]; then
    [[ -x .venv/$flavor/bin/python ]] ||
        { echo "[main] no .venv/$flavor: run bash scripts/setup.sh first" >&2; exit 1; }
elif [[ ${LJBREAK_MAIN_SETUP:-1} != 0 ]]; then
    bash scripts/setup.sh
fi

deck=inputs/soil_layer.in
# the sweep's identity of the deck (a folder made for another deck is refused by the sweep)
hash=$(scripts/with-lammps "$flavor" python -m ljbreak deck-hash --deck "$deck" --short)
out=${1:-$repo/output/soil-layer-presets-$flavor-$size-$hash}
jobs=()
[[ -n ${LJBREAK_MAIN_JOBS:-} ]] && jobs=(-j "$LJBREAK_MAIN_JOBS")
cmd=(scripts/with-lammps "$flavor" python -m ljbreak presets "$out" --size "$size" "${jobs[@]}")

echo "[main] $flavor LAMMPS, size $size, presets weak medium strong -> $out"
if [[ $dry == 1 ]]; then
    echo "[main] dry run: ${cmd[*]}"
    exit 0
fi
start=$SECONDS
rc=0
"${cmd[@]}" || rc=$?
echo "[main] done in $((SECONDS - start)) s (exit status $rc)"
# exit status 0 or 1 (some runs failed): the sweep ran and drew its report; anything else
# (2: refused, bad input) left the folder as it was, whose report is not this run's
if ((rc <= 1)) && [[ -f $out/report.html ]]; then
    echo "[main] figures and report: $out"
    echo "[main]   $out/report.html"
    echo "[main]   $out/report.md"
    echo "[main]   $out/results.csv"
else
    echo "[main] no report from this run (see the messages above)"
fi
exit "$rc"
