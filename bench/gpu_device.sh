#!/usr/bin/env bash
# The GPU benchmark on a lent machine with an NVIDIA GPU and no network:
# lj/break/gpu against CPU lj/break and stock lj/cut/gpu (bench/gpu_bench.py), from a pack
# built here.
#
#   bash bench/gpu_device.sh pack        here, after scripts/setup.sh gpu: the gpu flavour's
#                                        LAMMPS, the plugin, Open MPI with PMIx and every
#                                        shared library they need that is not glibc's, into
#                                        build/gpu-device/ (< 64 MiB; carry it)
#   bash bench/gpu_device.sh run smoke   there (<= 90 s): 10^5 atoms, intact and fracturing,
#                                        lj/break/gpu against CPU lj/break row by row
#                                        (energy, |F|, the broken-bond series); one verdict
#   bash bench/gpu_device.sh run main    there (<= 6 min): 10^6 atoms, intact and fracturing,
#                                        lj/break/gpu and lj/cut/gpu on 1, 4, 8, 16 ranks
#                                        sharing the GPU, CPU lj/break on 1, 2, 4, 8, 16
#   bash bench/gpu_device.sh run quick   the suite's test, here on PoCL from a copy of the
#                                        pack (tests/test_gpu_bench.py): 4,000 atoms
#   bash bench/gpu_device.sh run ARGS    gpu_bench.py with these arguments
#
# gpu_bench.py runs under the machine's python3, which needs numpy (checked first);
# LJBREAK_GPU_PYTHON=PATH names another Python (e.g. .venv/gpu/bin/python after setup.sh gpu).
#
# Results: $OUT/bench-gpu/ (results.md, results.json, check.json, run.log: 4 files; the runs'
# folders go to a temporary folder). LJBREAK_GPU_PACK=DIR names another pack folder.
#
# The pack's programs are wrappers that give only themselves the pack's library path, Open
# MPI's OPAL_PREFIX and PMIx's install prefix: the machine's own python3 (which runs
# gpu_bench.py) keeps its environment. NVIDIA's OpenCL comes with the driver
# (libnvidia-opencl.so.1), listed by an .icd file in /etc/OpenCL/vendors; where there is
# none, the library is looked for in ldconfig's cache, LD_LIBRARY_PATH, /usr/local/nvidia/lib*
# and /usr/lib/x86_64-linux-gnu, and named in a private OCL_ICD_VENDORS folder.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
pack=${LJBREAK_GPU_PACK:-$repo/build/gpu-device}
multiarch=x86_64-linux-gnu
say() { echo "[gpu_device] $*"; }

# glibc's own libraries: the machine's, never carried
system_lib() { [[ $1 =~ ^(libc|libm|libdl|librt|libpthread|ld-linux-x86-64|linux-vdso)\. ]]; }

# wrapper NAME DIR: DIR/NAME runs libexec/NAME of the pack with the pack's environment
wrapper() {
    local name=$1 dir=$2 up
    up=$(realpath --relative-to="$pack/$dir" "$pack")
    cat > "$pack/$dir/$name" <<EOF
#!/bin/sh
root=\$(cd "\$(dirname "\$(readlink -f "\$0")")/$up" && pwd)
LD_LIBRARY_PATH=\$root/lib:\$root/usr/lib/$multiarch/openmpi/lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}
OPAL_PREFIX=\$root/usr PMIX_INSTALL_PREFIX=\$root/usr/lib/$multiarch/pmix2
export LD_LIBRARY_PATH OPAL_PREFIX PMIX_INSTALL_PREFIX
exec "\$root/libexec/$name" "\$@"
EOF
    chmod +x "$pack/$dir/$name"
}

pack() {
    local lmpdir=$repo/build/lammps-gpu/double libdir=/usr/lib/$multiarch
    [[ -x $lmpdir/lmp && -f build/gpu/ljbreakplugin.so ]] ||
        { echo "[gpu_device] build the gpu flavour first: scripts/setup.sh gpu" >&2; exit 1; }
    rm -rf "$pack"
    mkdir -p "$pack/bin" "$pack/lib" "$pack/libexec" "$pack/usr/bin" "$pack/usr/lib/$multiarch" "$pack/usr/share"
    cp "$lmpdir/lmp" "$lmpdir/ocl_get_devices" "$pack/libexec/"
    cp -L /usr/bin/orterun /usr/bin/orted "$pack/libexec/"
    cp -L "$lmpdir/liblammps.so.0" build/gpu/ljbreakplugin.so "$pack/lib/"
    # Open MPI finds its components and help texts below OPAL_PREFIX, PMIx its plugins below
    # PMIX_INSTALL_PREFIX, in Debian's layout
    cp -a "$libdir/openmpi" "$libdir/pmix2" "$pack/usr/lib/$multiarch/"
    rm -rf "$pack/usr/lib/$multiarch/openmpi/include"
    cp -a /usr/share/openmpi "$pack/usr/share/"
    for name in lmp ocl_get_devices; do wrapper "$name" bin; done
    for name in orterun orted; do wrapper "$name" usr/bin; done
    ln -s orterun "$pack/usr/bin/mpirun"
    ln -s ../usr/bin/orterun "$pack/bin/mpirun"
    # every library those need, transitively, except glibc's
    local objects=("$pack"/libexec/* "$pack"/lib/*.so* $(find "$pack/usr/lib" -name '*.so*'))
    { ldd "${objects[@]}" 2>/dev/null || true; } | awk '$2 == "=>" && $3 ~ /^\// {print $3}' | sort -u |
        while read -r lib; do
            system_lib "${lib##*/}" || [[ -e $pack/lib/${lib##*/} ]] || cp -L "$lib" "$pack/lib/"
        done
    say "packed $(du -sh "$pack" | cut -f1) into $pack (carry it: build/gpu-device)"
}

# the first libnvidia-opencl.so.1 that the loader's cache, LD_LIBRARY_PATH or the usual
# driver folders hold (empty if none)
nvidia_opencl() {
    local dirs=() d cache
    cache=$(ldconfig -p 2>/dev/null || true)     # whole, then parsed: no pipe for SIGPIPE to break
    d=$(awk '/libnvidia-opencl\.so\.1 / {print $NF}' <<<"$cache")
    [[ -n $d ]] && dirs+=("$(dirname "${d%%$'\n'*}")")
    IFS=: read -r -a extra <<<"${LD_LIBRARY_PATH:-}"
    dirs+=("${extra[@]}" /usr/local/nvidia/lib64 /usr/local/nvidia/lib /usr/lib/$multiarch /usr/lib64)
    for d in "${dirs[@]}"; do
        [[ -n $d && -e $d/libnvidia-opencl.so.1 ]] && { echo "$d/libnvidia-opencl.so.1"; return; }
    done
}

run() {
    local args=("$@") work
    case ${args[*]:-} in
        smoke) args=(--compare --atoms 1e5 --steps 500 --prestrain 1.06 --gpu-ranks 1 --cpu-ranks 1) ;;
        main) args=(--atoms 1e6 --steps 500 --prestrain 1.06 --gpu-ranks 1,4,8,16 --cpu-ranks 1,2,4,8,16) ;;
        quick) args=(--quick --cpu-ranks 1,2) ;;
        "") echo "usage: bash bench/gpu_device.sh run smoke|main|quick|GPU_BENCH_ARGS" >&2; exit 2 ;;
    esac
    # gpu_bench.py needs numpy: a plain shell's python3 (Debian's) has none unless python3-numpy
    # is installed; say so before anything runs, not with a traceback after the pack's checks
    local py=${LJBREAK_GPU_PYTHON:-python3}
    if ! "$py" -c 'import numpy' 2>/dev/null; then
        echo "[gpu_device] bench/gpu_bench.py needs numpy, which $(command -v "$py" || echo "$py") lacks:" \
             "install it (Debian: apt-get install python3-numpy), or name a Python that has it" \
             "(LJBREAK_GPU_PYTHON=.venv/gpu/bin/python bash bench/gpu_device.sh run $*)" >&2
        exit 1
    fi
    [[ -x $pack/bin/lmp ]] || { echo "[gpu_device] no $pack: run 'bench/gpu_device.sh pack' first" >&2; exit 1; }
    local out=${OUT:-$repo/build}/bench-gpu
    work=$(mktemp -d "${TMPDIR:-/tmp}/ljbreak-gpu-runs.XXXXXX")
    export PATH=$pack/bin:$pack/usr/bin:$PATH       # usr/bin: orted, which a singleton starts
    export PYTHONPATH=$repo/python
    export LJBREAK_FLAVOR=gpu LJBREAK_PLUGIN=$pack/lib/ljbreakplugin.so LAMMPS_PLUGIN_PATH=$pack/lib
    export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    if ! ls /etc/OpenCL/vendors/*.icd >/dev/null 2>&1 && [[ -z ${OCL_ICD_VENDORS:-} ]]; then
        local icd
        icd=$(nvidia_opencl)
        [[ -n $icd ]] || { echo "[gpu_device] no OpenCL ICD in /etc/OpenCL/vendors and no libnvidia-opencl.so.1" \
                                "(ldconfig, LD_LIBRARY_PATH, /usr/local/nvidia/lib*, /usr/lib/$multiarch)" >&2; exit 1; }
        mkdir -p "$work/vendors"
        echo "$icd" > "$work/vendors/nvidia.icd"
        export OCL_ICD_VENDORS=$work/vendors
        say "OpenCL: $icd (no .icd file in /etc/OpenCL/vendors)"
    fi
    say "glibc $(ldd --version | head -1 | awk '{print $NF}') (the pack was built on 2.36)"
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv 2>/dev/null || true
    ocl_get_devices
    mkdir -p "$out"
    "$py" bench/gpu_bench.py --repeats 1 "${args[@]}" --out "$out" --work "$work" 2>&1 | tee "$out/run.log"
}

case ${1:-} in
    pack) pack ;;
    run) shift; run "$@" ;;
    *) echo "usage: bash bench/gpu_device.sh pack | run smoke|main|quick|GPU_BENCH_ARGS" >&2; exit 2 ;;
esac
