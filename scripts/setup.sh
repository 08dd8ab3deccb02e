#!/usr/bin/env bash
# Make a Debian 12 machine ready to build and test ljbreak against both LAMMPS
# builds: Debian's LAMMPS 29 Sep 2021 and the PyPI lammps wheel (22 Jul 2025).
# Idempotent: a second run only checks and rebuilds what changed.
# Run as root (apt); everything else goes under build/ and .venv/.
#
#   scripts/setup.sh                  the two builds above
#   scripts/setup.sh gpu [mixed]      and the gpu flavour: LAMMPS built from source with
#                                     the GPU package (OpenCL, PoCL as the CPU device;
#                                     double precision unless mixed), once: 8 min on a
#                                     fresh 2-core machine, up to 19 min under load
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
start=$SECONDS
say() { echo "[setup] $*"; }
extra=${1:-}
gpu_prec=${2:-double}
if [[ -n $extra && $extra != gpu ]] || [[ $gpu_prec != double && $gpu_prec != mixed ]]; then
    echo "usage: scripts/setup.sh [gpu [double|mixed]]" >&2
    exit 2
fi

# --- a. Debian packages ------------------------------------------------------
# valgrind: bench/callgrind.py (its quick mode is in the suite)
apt_packages=(lammps liblammps-dev python3-lammps openmpi-bin libopenmpi-dev
              python3-venv python3-pip dpkg-dev cmake ninja-build g++ git xz-utils munge slurm-wlm
              valgrind)
# the gpu flavour: OpenCL's loader and headers, PoCL (a CPU OpenCL device), Python headers
# (bubblewrap: the sandbox in which tests/test_gpu_bench.py runs the device pack)
[[ ${1:-} != gpu ]] || apt_packages+=(ocl-icd-opencl-dev opencl-headers pocl-opencl-icd
                                      clinfo python3-dev bubblewrap)
missing=()
for p in "${apt_packages[@]}"; do
    status=$(dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null || true)
    [[ $status == ii* ]] || missing+=("$p")
done
if ((${#missing[@]})); then
    if ((EUID != 0)); then
        echo "[setup] missing Debian packages: ${missing[*]}; run as root" >&2
        exit 1
    fi
    say "apt: installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get -qq update
    apt-get -qq install -y "${missing[@]}" >/dev/null
else
    say "apt: all packages present"
fi

# --- b. headers of Debian's LAMMPS source package ----------------------------
debian_src=$repo/build/lammps-20210929-src
say "headers: $debian_src"
bash scripts/fetch-debian-headers.sh "$debian_src"

# --- c. virtual environments -------------------------------------------------
# Both from Debian's Python 3.11, whose dist-packages hold Debian's lammps module.
py=/usr/bin/python3

# A venv names its own folder (script shebangs, activate, pyvenv.cfg) and the
# editable install names the checkout's python/: in a moved or copied checkout
# they would run and import the old one. Rewriting the old checkout's path in
# the venv's text files is enough (pyvenv.cfg records where it was made).
relocate_venv() {
    local name=$1 venv=$repo/.venv/$1 old
    [[ -f $venv/pyvenv.cfg ]] || return 0
    old=$(sed -n "s|^command = .* -m venv \(--[^ ]* \)*\(/.*\)/\.venv/$name\$|\2|p" \
          "$venv/pyvenv.cfg")
    [[ -n $old && $old != "$repo" ]] || return 0
    say "venv $name: the checkout moved: it was made in $old;" \
        "repointing its scripts and editable install"
    # each file replaced whole (same mode); pyvenv.cfg, which says where the venv
    # is, last: a setup stopped half-way redoes the rest next time
    local rewrite='
import os, shutil, sys
old, new = map(os.fsencode, sys.argv[1:3])
for path in sys.argv[3:]:
    with open(path, "rb") as f:
        text = f.read()
    with open(path + ".relocating", "wb") as f:
        f.write(text.replace(old, new))
    shutil.copymode(path, path + ".relocating")
    os.replace(path + ".relocating", path)'
    { grep -rlIZF --exclude-dir=__pycache__ --exclude=pyvenv.cfg -- "$old/" "$venv" \
          || (($? == 1)); } | xargs -0 -r "$py" -c "$rewrite" "$old/" "$repo/"
    "$py" -c "$rewrite" "$old/" "$repo/" "$venv/pyvenv.cfg"
}

# make_venv NAME VENV_ARGS -- PIP_REQUIREMENTS...
make_venv() {
    local name=$1 venv=$repo/.venv/$1 stamp hash
    shift
    relocate_venv "$name"
    local venv_args=()
    while [[ $1 != -- ]]; do venv_args+=("$1"); shift; done
    shift
    # The stamp records what was installed; pip runs again only when the
    # requirements, pyproject.toml or the interpreter change.
    hash=$( { printf '%s\n' "${venv_args[@]}" "$@"; cat pyproject.toml; "$py" -VV; } \
            | sha256sum | cut -d' ' -f1)
    stamp=$venv/.ljbreak-setup-stamp
    if [[ -x $venv/bin/python && -f $stamp && $(<"$stamp") == "$hash" ]]; then
        say "venv $name: up to date"
        return
    fi
    say "venv $name: installing $*"
    [[ -x $venv/bin/python ]] || "$py" -m venv "${venv_args[@]}" "$venv"
    "$venv/bin/python" -m pip install -q --disable-pip-version-check "$@"
    # The checkout's package, as an editable install would give it, but without
    # building: pip install of pyproject.toml builds the plugin against the PyPI
    # wheel (the install for users), and the plugins here are build/FLAVOR's.
    local site
    site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
    echo "$repo/python" > "$site/ljbreak-checkout.pth"
    printf '#!%s\nimport sys\nfrom ljbreak.__main__ import main\nsys.exit(main())\n' \
        "$venv/bin/python" > "$venv/bin/ljbreak"
    chmod +x "$venv/bin/ljbreak"
    echo "$hash" > "$stamp"
}

# Post-processing (python/ljbreak: sweeps, MDAnalysis analyses, figures), versions
# verified to install on Debian 12's Python 3.11; Pillow comes with matplotlib.
post=(mdanalysis==2.11.0 matplotlib==3.11.2 tqdm==4.70.1 pyyaml==6.0.3)
make_venv debian --system-site-packages -- pytest numpy "${post[@]}"
# ruff: the linter scripts/test.sh runs (rules in pyproject.toml)
make_venv current -- lammps==2025.7.22.4.0 mpich==5.0.2 pytest numpy ruff==0.17.8 "${post[@]}"

# --- d. the plugin, once per LAMMPS build ------------------------------------
# CMake refuses a build folder whose cache names another source or build folder
# (a moved or copied checkout); its absolute paths are everywhere: start afresh.
fresh_if_moved() {
    local dir=$repo/build/$1 src was
    [[ -f $dir/CMakeCache.txt ]] || return 0
    src=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$dir/CMakeCache.txt")
    was=$(sed -n 's/^CMAKE_CACHEFILE_DIR:INTERNAL=//p' "$dir/CMakeCache.txt")
    [[ $src == "$repo" && $was == "$dir" ]] && return 0
    say "build $1: the checkout moved: CMakeCache.txt is for $was (source $src); building afresh"
    rm -rf "$dir"
}

if [[ -f CMakeLists.txt ]]; then
    wheel_cmake=$(.venv/current/bin/python -c \
        'import lammps, os; print(os.path.join(os.path.dirname(lammps.__file__), "cmake"))')
    fresh_if_moved debian
    say "build debian: build/debian"
    scripts/with-lammps debian cmake -S . -B build/debian -G Ninja \
        -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=/usr/bin/mpicxx \
        -DLJBREAK_LAMMPS=debian -DLJBREAK_DEBIAN_SRC="$debian_src" >/dev/null
    scripts/with-lammps debian cmake --build build/debian
    fresh_if_moved current
    say "build current: build/current"
    scripts/with-lammps current cmake -S . -B build/current -G Ninja \
        -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER="$repo/.venv/current/bin/mpicxx" \
        -DLJBREAK_LAMMPS=current -DCMAKE_PREFIX_PATH="$wheel_cmake" >/dev/null
    scripts/with-lammps current cmake --build build/current
    # Installed for Debian's LAMMPS, so that a plain lmp -in soil_layer.in (whose first
    # line imports ljbreak in LAMMPS's python) works in any shell: the package, the
    # plugin and the deck into /usr/local/lib/python3.11/dist-packages/ljbreak (on Debian's
    # sys.path). Without root: cmake --install build/debian --prefix DIR, and
    # PYTHONPATH=DIR/lib/python3.11/dist-packages (docs/install.md). LJBREAK_NO_SYSTEM_INSTALL=1 skips it.
    if ((EUID == 0)) && [[ -z ${LJBREAK_NO_SYSTEM_INSTALL:-} ]]; then
        say "install debian: ljbreak with its plugin into /usr/local/lib/python3.11/dist-packages"
        cmake --install build/debian --prefix /usr/local >/dev/null
        # the ljbreak command in any shell: this checkout's current build (README, "The
        # ljbreak command"); LJBREAK_FLAVOR=debian picks the other one
        # (a /usr/local/bin/ljbreak that no setup.sh wrote, e.g. a system-wide pip install's,
        # is left as it is)
        if [[ -e /usr/local/bin/ljbreak ]] && ! grep -q '^# written by .*/scripts/setup.sh$' /usr/local/bin/ljbreak; then
            say "install: /usr/local/bin/ljbreak exists and is not this setup's: left as it is" \
                "(scripts/with-lammps current ljbreak ... runs this checkout's)"
        else
            say "install: /usr/local/bin/ljbreak (runs scripts/with-lammps \${LJBREAK_FLAVOR:-current} ljbreak)"
            printf '#!/bin/sh\n# written by %s/scripts/setup.sh\nexec %q "${LJBREAK_FLAVOR:-current}" ljbreak "$@"\n' \
                "$repo" "$repo/scripts/with-lammps" > /usr/local/bin/ljbreak.new
            chmod 755 /usr/local/bin/ljbreak.new
            mv /usr/local/bin/ljbreak.new /usr/local/bin/ljbreak
        fi
    else
        say "install debian: skipped (not root, or LJBREAK_NO_SYSTEM_INSTALL); see docs/install.md"
    fi
else
    say "no CMakeLists.txt yet: plugin not built"
fi

# --- e. the gpu flavour, on request ----------------------------------------
if [[ $extra == gpu ]]; then
    bash scripts/setup-gpu.sh "$gpu_prec"
    make_venv gpu --system-site-packages -- pytest numpy "${post[@]}"
    gpu_build=build/gpu
    [[ $gpu_prec == double ]] || gpu_build+=-$gpu_prec
    fresh_if_moved "${gpu_build#build/}"
    say "build gpu ($gpu_prec): $gpu_build"
    LJBREAK_GPU_PREC=$gpu_prec scripts/with-lammps gpu cmake -S . -B "$gpu_build" -G Ninja \
        -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=/usr/bin/mpicxx -DLJBREAK_LAMMPS=gpu \
        -DLJBREAK_GPU_LAMMPS_BUILD="$repo/build/lammps-gpu/$gpu_prec" \
        -DLJBREAK_GPU_LAMMPS_SRC="$repo/build/lammps-gpu/src" >/dev/null
    scripts/with-lammps gpu cmake --build "$gpu_build"
fi

# --- f. summary ------------------------------------------------------------
say "done in $((SECONDS - start)) s"
say "  Debian LAMMPS:  /usr/bin/lmp, python .venv/debian/bin/python, plugin build/debian/ljbreakplugin.so"
say "  PyPI LAMMPS:    .venv/current/bin/lmp, python .venv/current/bin/python, plugin build/current/ljbreakplugin.so"
say "  source headers: build/lammps-20210929-src/src"
if [[ $extra == gpu ]]; then
    say "  GPU LAMMPS:     build/lammps-gpu/$gpu_prec/lmp (OpenCL), plugin $gpu_build/ljbreakplugin.so"
fi
say "  run a command:  scripts/with-lammps debian|current|gpu CMD...   tests: scripts/test.sh"
if [[ -x /usr/local/bin/ljbreak ]] && grep -qF "$repo/scripts/with-lammps" /usr/local/bin/ljbreak; then
    say "  the command:    ljbreak ... (/usr/local/bin/ljbreak: the current build's environment)"
fi
