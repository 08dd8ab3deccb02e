#!/usr/bin/env bash
# Build the `gpu` flavour's LAMMPS: Debian 12's LAMMPS source (29 Sep 2021, the
# package whose headers the default setup already fetches) with the GPU package
# on OpenCL, PLUGIN, MOLECULE, PYTHON (the decks' load line) and MPI (Open MPI),
# into build/lammps-gpu/.
# Called by `scripts/setup.sh gpu` (which installs the Debian packages); cached: a
# second run with the same settings does nothing.
#
#   scripts/setup-gpu.sh [double|mixed]    GPU_PREC, default double
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
say() { echo "[setup gpu] $*"; }
prec=${1:-${LJBREAK_GPU_PREC:-double}}
case $prec in
    double|mixed) ;;
    *) echo "[setup gpu] GPU precision must be double or mixed, not '$prec'" >&2; exit 2 ;;
esac

# --- a. OpenCL (the loader, headers, PoCL) and Python headers: scripts/setup.sh gpu
for p in ocl-icd-opencl-dev opencl-headers pocl-opencl-icd python3-dev; do
    dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null | grep -q '^ii' ||
        { echo "[setup gpu] Debian package $p is missing: run scripts/setup.sh gpu" >&2; exit 1; }
done

# --- b. the full source tree (cmake/, src/, lib/gpu/, python/) -------------
# The same source package as the default setup's headers, fetched the same way.
top=$repo/build/lammps-gpu
src=$top/src
if [[ ! -f $src/lib/gpu/lal_base_atomic.h || ! -f $src/cmake/CMakeLists.txt ]]; then
    say "source: fetching Debian's LAMMPS source package"
    mkdir -p "$top"
    tarball=$top/lammps-source.tar.xz
    LJBREAK_SOURCE_TARBALL=$tarball bash scripts/fetch-debian-headers.sh
    rm -rf "$src.partial" && mkdir -p "$src.partial"
    tar -xf "$tarball" -C "$src.partial" --strip-components=1 \
        --wildcards '*/cmake/*' '*/src/*' '*/lib/gpu/*' '*/python/*'
    rm -rf "$src" "$tarball" && mv "$src.partial" "$src"
fi

# --- c. one change to lib/gpu: host-built lists always in the packed layout ---
# With one lane per atom, Neighbor::get_host copies a host list through a
# sub-buffer at byte offset 4 inum, which PoCL 3.1 refuses unless inum is a
# multiple of 32 (CL_MISALIGNED_SUB_BUFFER_OFFSET, "OpenCL error ... -13": lj/cut/gpu
# with -pk gpu 1 neigh no stops for most atom counts). The packed layout, which
# the library already uses for several lanes per atom, copies without offsets.
patch_id="packed-host-lists"
sed -i 's|if (_threads_per_atom>1 \&\& gpu_nbor==0) {|if (gpu_nbor==0) {  // ljbreak setup-gpu.sh: packed for one lane too|' \
    "$src"/lib/gpu/lal_base_{atomic,charge,dipole,dpd}.cpp
grep -q "ljbreak setup-gpu.sh" "$src/lib/gpu/lal_base_atomic.cpp"

# --- c2. one change to src/main.cpp: an error before the input runs is seen ---------
# Built with exceptions, main() catches error->one()'s exception and calls MPI_Abort
# without flushing stdout, where the message is waiting: "lmp -in missing.in" into a
# pipe printed only Open MPI's MPI_ABORT block, not "Cannot open input script".
patch_id+=" main-flush"
grep -q "ljbreak setup-gpu.sh" "$src/src/main.cpp" ||
    sed -i 's|^    MPI_Abort(ae.universe, 1);|    fflush(stdout);  // ljbreak setup-gpu.sh: the message error->one() printed\n    MPI_Abort(ae.universe, 1);|' \
        "$src/src/main.cpp"
grep -q "ljbreak setup-gpu.sh" "$src/src/main.cpp"

# --- d. configure and build (Release, shared, MPI, exceptions) ---------------
build=$top/$prec
# USE_STATIC_OPENCL_LOADER=no: the default downloads a loader; Debian's ocl-icd is used.
flags=(-DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=/usr/bin/mpicxx -DBUILD_MPI=on
       -DBUILD_SHARED_LIBS=on -DLAMMPS_EXCEPTIONS=on -DPKG_GPU=on -DGPU_API=opencl
       -DGPU_PREC="$prec" -DUSE_STATIC_OPENCL_LOADER=no -DPKG_PLUGIN=on -DPKG_MOLECULE=on -DPKG_PYTHON=on)
# The plugin compiles against the build tree (liblammps.so, CMakeCache.txt) and the
# source tree's headers (cmake/ljbreak_gpu.cmake): nothing is installed.
stamp="${flags[*]} $patch_id"
if [[ -x $build/lmp && -f $build/.ljbreak-stamp && $(<"$build/.ljbreak-stamp") == "$stamp" ]]; then
    say "LAMMPS ($prec): up to date in $build"
    exit 0
fi
say "LAMMPS ($prec): building in $build (5-17 min on 2 cores, depending on the load; log $build/build.log)"
mkdir -p "$build"
start=$SECONDS
cmake -S "$src/cmake" -B "$build" -G Ninja "${flags[@]}" > "$build/build.log" 2>&1
# a progress line every minute: ninja's [done/total] from the log
ninja -C "$build" -j2 >> "$build/build.log" 2>&1 &
ninja_pid=$!
next=60
while kill -0 "$ninja_pid" 2>/dev/null; do
    sleep 1
    if ((SECONDS - start >= next)); then
        say "LAMMPS ($prec): $(grep -o '^\[[0-9]*/[0-9]*\]' "$build/build.log" | tail -1) after $((SECONDS - start)) s"
        next=$((next + 60))
    fi
done
wait "$ninja_pid" || { tail -30 "$build/build.log" >&2; exit 1; }
echo "$stamp" > "$build/.ljbreak-stamp"
say "LAMMPS ($prec): built in $((SECONDS - start)) s"
