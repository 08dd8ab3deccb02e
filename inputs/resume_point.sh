# resume_point.sh -- the one rule for the restart that -var resume DIR continues from, run
# by resume.in and by Python (ljbreak.record.resume_point), so that both choose alike (a sh
# script: a plain lmp without Python must choose too, and LAMMPS's input language cannot
# list a folder).
#   sh resume_point.sh DIR
# The newest DIR/restart.<step> that is whole: the log shows it (a thermo row of the last
# run at or after its step: LAMMPS writes a step's restart file before its thermo row) and
# it ends with LAMMPS's end-of-file mark (a file cut by a kill does not; read_restart would
# stop with "Incomplete or corrupted"). None in a run that is complete (COMPLETED) or that
# did not reach stage 2b (no t0.restart or log.lammps). Prints LAMMPS input, for resume.in
# to include: rstep (the step, -1: none), rnskip and rskip (the newer restarts skipped and
# why, newest first; "none": none; a file-style variable holds only a line's first word on
# 2021, hence an input file).
cd "$1" || exit 1
step=-1
n=0
skip=
if [ ! -e COMPLETED ] && [ -f t0.restart ] && [ -f log.lammps ]; then
  last=$(awk '/^ *Step /{n=NF} n && NF==n && $1 ~ /^[0-9]+$/ {s=$1} END{print s+0}' log.lammps)
  for s in $(ls | sed -n 's/^restart[.]\([0-9][0-9]*\)$/\1/p' | sort -n -r); do
    if [ "$s" -gt "$last" ]; then
      why="after the last thermo row of the log, step $last: not known whole"
    elif [ "$(tail -c 16 "restart.$s" | tr -d '\000')" != "LammpS RestartT" ]; then
      why="cut short: no end-of-file mark"
    else
      step=$s
      break
    fi
    skip="$skip${skip:+, }restart.$s ($why)"
    n=$((n + 1))
  done
fi
printf 'variable rstep equal %s\nvariable rnskip equal %s\nvariable rskip string "%s"\n' "$step" "$n" "${skip:-none}"
