#!/usr/bin/env bash
# Measure the factors quoted in docs/soil_layer.md and docs/savings.md ("skip what the scene
# doesn't need"), side by side in one go, on the default-size packing.
#   scripts/with-lammps debian inputs/bench/factors.sh [--quick] [REPEATS]
# Each variant runs REPEATS times (default 3); the table gives the fastest loop time.
# Needs a few minutes; writes only under a temporary folder. --quick (the suite's smoke
# test): the small size's packing (gap 30, g 0.02), 400 steps a run, one repeat, 4 ranks
# for the grid counts.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
size=default nsteps=4000 gap=60 g=0.01 nmany=16
if [[ ${1:-} == --quick ]]; then
    shift
    size=small nsteps=400 gap=30 g=0.02 nmany=4
    set -- "${1:-1}"
fi
repeats=${1:-3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

echo "# stage 1 of the $size size (cached in $tmp)" >&2
lmp -in "$here/../soil_layer.in" -log none -screen none -nocite -var stage 1 -var size "$size" \
    -var outdir "$tmp/s1" -var cache "$tmp/cache" >/dev/null
s1=$(ls "$tmp"/cache/stage1-*.restart)
printf '%s\nread_restart %s\nwrite_data %s nocoeff\n' "$(head -1 "$here/bench_soil_layer.in")" "$s1" \
    "$tmp/s1.data" >"$tmp/to_data.in"
lmp -in "$tmp/to_data.in" -log none -screen none -nocite >/dev/null

np2=(mpirun -np 2)
[[ ${LJBREAK_FLAVOR:-} == debian ]] && np2=(mpirun --oversubscribe -np 2)
once() {  # loop time of one run of the bench deck with "$@" (a first "np2": on 2 ranks)
    local launch=()
    [[ ${1:-} == np2 ]] && { launch=("${np2[@]}"); shift; }
    "${launch[@]}" lmp -in "$here/bench_soil_layer.in" -log "$tmp/log" -screen none -nocite \
        -var s1 "$s1" -var data "$tmp/s1.data" -var dumpdir "$tmp" \
        -var nsteps "$nsteps" -var gap "$gap" -var g "$g" "$@" >/dev/null
    awk '/^Loop time of/ {t = $4} END {print t}' "$tmp/log"
}
min() { awk -v a="$1" -v b="$2" 'BEGIN {print (b == "" || a + 0 < b + 0) ? a : b}'; }
row() {  # name, variant A args (";"-separated), variant B args: A and B alternate
    local name=$1 a="" b=""
    IFS=';' read -r -a A <<<"$2"; IFS=';' read -r -a B <<<"$3"
    for ((k = 0; k < repeats; k++)); do
        a=$(min "$(once "${A[@]}")" "$a"); b=$(min "$(once "${B[@]}")" "$b")
    done
    printf '| %s | %.3f | %.3f | %.2f |\n' "$name" "$a" "$b" "$(awk -v a="$a" -v b="$b" 'BEGIN {print b / a}')"
}
echo "flavor: ${LJBREAK_FLAVOR:-?}, $(nproc) cores, best of $repeats alternating runs, $size-size packing, $nsteps steps a run, $(grep '^soil_layer: parameters' "$tmp/s1/log.lammps" | grep -o ' N=[0-9]*') soil particles"
echo "| choice | chosen: loop s | alternative: loop s | factor |"
echo "|---|---|---|---|"
row "stage 1 pair style at rest: lj/cut vs lj/break" \
    "-var;pair;ljcut;-var;remove;no" "-var;pair;ljbreak;-var;remove;no"
row "exclude type 2 2 vs none (stage 2)" "-var;exclude;yes" "-var;exclude;no"
row "skin 0.3 every 1 check yes vs skin 0.1" "-var;skin;0.3" "-var;skin;0.1"
row "skin 0.3 every 1 check yes vs skin 0.6" "-var;skin;0.3" "-var;skin;0.6"
row "skin 0.3 every 1 check yes vs every 20 check no" "-var;skin;0.3" "-var;every;20;-var;check;no"
row "thermo every 100 vs every step" "-var;thermo_n;100" "-var;thermo_n;1"
row "energy+virial on thermo steps vs tallied every step, not printed" "-var;thermo_n;100" \
    "-var;thermo_n;100;-var;tally_n;1"
row "dimension 2 vs the layer in a 3D box (3D neighbour bins, kernel, comm)" "-var;dim;2" "-var;dim;3"
row "2 ranks: processors * 1 1 vs 1 * 1 (layers)" "np2;-var;grid;slab" "np2;-var;grid;layers"
row "2 ranks: processors * 1 1 vs LAMMPS's default grid" "np2;-var;grid;slab" "np2;-var;grid;auto"
row "dump every 600 steps vs every step" "-var;dump_n;600" "-var;dump_n;1"
# the accelerated variants of lj/cut that stage 1 can use unchanged (Debian: OPT; PyPI: OMP)
if [[ ${LJBREAK_FLAVOR:-} == debian ]]; then
    row "stage 1 at rest: lj/cut vs lj/cut/opt (-sf opt)" "-var;pair;ljcut;-var;remove;no" \
        "-sf;opt;-var;pair;ljcut;-var;remove;no"
else
    row "stage 1 at rest: lj/cut vs lj/cut/omp, 1 thread (-sf omp)" "-var;pair;ljcut;-var;remove;no" \
        "-sf;omp;-var;pair;ljcut;-var;remove;no"
fi
# processors * 1 1: LAMMPS's default grid is the same slab grid up to about 2 W/height
# ranks (9 at the default size, where the box is sized by the loose stage-1 column); at
# 16 it cuts the box horizontally too. Atoms per rank (not timed: 16 ranks on 2 cores);
# max/avg is the load imbalance, i.e. the slowdown the fullest rank imposes.
npmany=(mpirun -np "$nmany")
[[ ${LJBREAK_FLAVOR:-} == debian ]] && npmany=(mpirun --oversubscribe -np "$nmany")
for grid in slab auto; do
    "${npmany[@]}" lmp -in "$here/bench_soil_layer.in" -log "$tmp/log" -screen none -nocite \
        -var s1 "$s1" -var grid "$grid" -var nsteps 0 >/dev/null
    awk -v g="$grid" '/MPI processor grid/ {pg = $1 " " $2 " " $3 " " $4 " " $5}
        /^Nlocal:/ {printf "'"$nmany"' ranks, grid %s (%s): atoms per rank avg %s max %s min %s, max/avg %.2f\n", g, pg, $2, $4, $6, $4 / $2}' "$tmp/log"
done
