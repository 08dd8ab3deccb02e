#!/usr/bin/env bash
# The GPU benchmark on a machine with an NVIDIA GPU and no internet (issue 13):
# 2D lattices of 10^5, 10^6 and 10^7 atoms, intact and fracturing, lj/break/gpu
# against lj/cut/gpu and CPU lj/break on all cores with MPI (bench/gpu_bench.py).
#
#   bash bench/gpu_device.sh pack     here, after scripts/setup.sh gpu: gathers the
#                                     gpu flavour's LAMMPS, the plugin and every shared
#                                     library they need that is not glibc's, with Open
#                                     MPI's runtime, into build/gpu-device/ (< 64 MiB)
#   bash bench/gpu_device.sh run [quick | ARGS]  there, from the repository root with
#                                     build/gpu-device carried: checks the OpenCL
#                                     device, runs the benchmark, writes $OUT/bench-gpu;
#                                     ARGS replace gpu_bench.py's sizes; "quick" is
#                                     gpu_bench.py --quick on 2 CPU ranks, which the suite
#                                     runs here on PoCL from a copy of the pack
#                                     (tests/test_gpu_bench.py)
# LJBREAK_GPU_PACK=DIR names another pack folder than build/gpu-device, for both.
#
# NVIDIA's OpenCL comes with the driver (libnvidia-opencl.so.1), listed by an .icd
# file under /etc/OpenCL/vendors; where none is, one is written into a private
# OCL_ICD_VENDORS folder. Not yet run on a GPU: see docs/gpu.md.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
pack=${LJBREAK_GPU_PACK:-$repo/build/gpu-device}
multiarch=x86_64-linux-gnu
say() { echo "[gpu_device] $*"; }

# glibc's own libraries: the machine's, never carried
system_lib() { [[ $1 =~ ^(libc|libm|libdl|librt|libpthread|ld-linux-x86-64|linux-vdso)\. ]]; }

pack() {
    local lmpdir=$repo/build/lammps-gpu/double ompi=/usr/lib/$multiarch/openmpi
    [[ -x $lmpdir/lmp && -f build/gpu/ljbreakplugin.so ]] ||
        { echo "[gpu_device] build the gpu flavour first: scripts/setup.sh gpu" >&2; exit 1; }
    rm -rf "$pack"
    mkdir -p "$pack/bin" "$pack/lib" "$pack/usr/bin" "$pack/usr/lib/$multiarch" "$pack/usr/share"
    cp "$lmpdir/lmp" "$lmpdir/ocl_get_devices" "$pack/bin/"
    cp -L "$lmpdir/liblammps.so.0" build/gpu/ljbreakplugin.so "$pack/lib/"
    # Open MPI finds its daemon, components and help texts below OPAL_PREFIX, in Debian's layout
    cp -a "$ompi" "$pack/usr/lib/$multiarch/"
    rm -rf "$pack/usr/lib/$multiarch/openmpi/include"
    cp -a /usr/share/openmpi "$pack/usr/share/"
    cp -L /usr/bin/orterun /usr/bin/orted "$pack/usr/bin/"
    cp -L /usr/bin/orterun "$pack/usr/bin/mpirun"
    # every library those need, transitively, except glibc's
    local objects=("$pack"/bin/* "$pack"/usr/bin/* "$pack"/lib/*.so* $(find "$pack/usr/lib" -name '*.so*'))
    { ldd "${objects[@]}" 2>/dev/null || true; } | awk '$2 == "=>" && $3 ~ /^\// {print $3}' | sort -u |
        while read -r lib; do
            system_lib "${lib##*/}" || [[ -e $pack/lib/${lib##*/} ]] || cp -L "$lib" "$pack/lib/"
        done
    say "packed $(du -sh "$pack" | cut -f1) into $pack (carry it: build/gpu-device)"
}

run() {
    local args=("$@")
    ((${#args[@]})) || args=(--atoms 1e5,1e6,1e7 --cpu-ranks "$(nproc)" --atom-steps 1e9)
    [[ ${args[*]} != quick ]] || args=(--quick --cpu-ranks 2)
    [[ -x $pack/bin/lmp ]] || { echo "[gpu_device] no $pack: run 'bench/gpu_device.sh pack' first" >&2; exit 1; }
    local out=${OUT:-$repo/build}/bench-gpu
    export PATH=$pack/bin:$pack/usr/bin:$PATH
    export LD_LIBRARY_PATH=$pack/lib:$pack/usr/lib/$multiarch/openmpi/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
    export OPAL_PREFIX=$pack/usr
    export PYTHONPATH=$repo/python
    export LJBREAK_FLAVOR=gpu LJBREAK_PLUGIN=$pack/lib/ljbreakplugin.so LAMMPS_PLUGIN_PATH=$pack/lib
    export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    if ! ls /etc/OpenCL/vendors/*.icd >/dev/null 2>&1 && [[ -z ${OCL_ICD_VENDORS:-} ]]; then
        local icd
        # the whole list into awk (an awk that exits early would kill ldconfig: SIGPIPE
        # under pipefail)
        icd=$(ldconfig -p | awk '/libnvidia-opencl\.so\.1 / && !found {print $NF; found = 1}')
        [[ -n $icd ]] || { echo "[gpu_device] no OpenCL ICD and no libnvidia-opencl.so.1" >&2; exit 1; }
        mkdir -p "$pack/vendors"
        echo "$icd" > "$pack/vendors/nvidia.icd"
        export OCL_ICD_VENDORS=$pack/vendors
    fi
    say "glibc $(ldd --version | head -1 | awk '{print $NF}') (the pack was built on 2.36)"
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv || true
    ocl_get_devices
    mkdir -p "$out"
    python3 bench/gpu_bench.py --repeats 1 "${args[@]}" --out "$out" 2>&1 | tee "$out/run.log"
}

case ${1:-} in
    pack) pack ;;
    run) shift; run "$@" ;;
    *) echo "usage: bash bench/gpu_device.sh pack|run" >&2; exit 2 ;;
esac
