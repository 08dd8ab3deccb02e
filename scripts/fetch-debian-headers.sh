#!/usr/bin/env bash
# Fetch the C++ headers of Debian's LAMMPS (29 Sep 2021) from its source package.
#
# Usage: scripts/fetch-debian-headers.sh [DEST]   (default: build/lammps-20210929-src)
#        LJBREAK_SOURCE_TARBALL=FILE scripts/fetch-debian-headers.sh
#            only fetch the whole source tarball, to FILE (scripts/setup-gpu.sh)
#
# liblammps-dev ships only 34 headers and lacks the bundled fmt 7 that utils.h
# includes, so a pair style cannot be compiled against it alone. The source
# package of the very same version has them. Its apt entry is derived from this
# machine's own apt sources (deb -> deb-src) in a private, throw-away apt state,
# so the system's apt configuration and lists stay untouched.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
dest=${1:-$repo/build/lammps-20210929-src}
mkdir -p "$dest"
dest=$(cd "$dest" && pwd)

tarball_out=${LJBREAK_SOURCE_TARBALL:-}
if [[ -z $tarball_out && -f $dest/src/pair.h && -f $dest/src/fmt/format.h ]]; then
    exit 0
fi

# The source version, without a binNMU suffix such as +b2 (source:Version).
version=$(dpkg-query -W -f='${source:Version}' liblammps-dev 2>/dev/null || true)
if [[ -z $version ]]; then
    echo "fetch-debian-headers: liblammps-dev is not installed (run scripts/setup.sh)" >&2
    exit 1
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/ljbreak-src.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/parts" "$tmp/lists/partial" "$tmp/cache/archives/partial" "$tmp/dl"
# apt downloads as the unprivileged _apt user, which must be able to write there.
chmod 755 "$tmp"
if id _apt >/dev/null 2>&1; then chown _apt "$tmp/dl"; fi
: > "$tmp/none.list"

shopt -s nullglob
for f in /etc/apt/sources.list.d/*.sources; do
    sed -E 's/^Types:.*$/Types: deb-src/' "$f" > "$tmp/parts/$(basename "$f")"
done
for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [[ -f $f ]] || continue
    sed -nE 's/^[[:space:]]*deb[[:space:]]+/deb-src /p' "$f" > "$tmp/parts/$(basename "$f")"
done
shopt -u nullglob

apt_private=(
    -o "Dir::Etc::SourceParts=$tmp/parts"
    -o "Dir::Etc::SourceList=$tmp/none.list"
    -o "Dir::State::Lists=$tmp/lists"
    -o "Dir::Cache=$tmp/cache"
)

echo "fetch-debian-headers: fetching LAMMPS source package $version" >&2
# An unreachable third-party entry must not stop us if Debian's answered.
apt-get -qq "${apt_private[@]}" update >&2 || echo "fetch-debian-headers: apt-get update reported errors, trying anyway" >&2
(cd "$tmp/dl" && apt-get -qq "${apt_private[@]}" source --download-only "lammps=$version" >&2)

orig=("$tmp"/dl/lammps_*.orig.tar.*)
if [[ ! -f ${orig[0]} ]]; then
    echo "fetch-debian-headers: no lammps_*.orig.tar.* was downloaded" >&2
    exit 1
fi

if [[ -n $tarball_out ]]; then
    mv "${orig[0]}" "$tarball_out"
    exit 0
fi

echo "fetch-debian-headers: unpacking headers into $dest/src" >&2
# Unpack beside DEST and move into place, so an interrupted run never leaves a
# half-filled DEST/src that the check at the top would accept.
part=$dest/.src.partial
rm -rf "$part"
mkdir -p "$part"
tar -xf "${orig[0]}" -C "$part" --strip-components=1 \
    --wildcards --no-wildcards-match-slash '*/src/*.h' '*/src/fmt/*'
if [[ ! -f $part/src/pair.h || ! -f $part/src/fmt/format.h ]]; then
    echo "fetch-debian-headers: pair.h or fmt/format.h missing from ${orig[0]##*/}" >&2
    exit 1
fi
rm -rf "$dest/src"
mv "$part/src" "$dest/src"
rmdir "$part"
