#!/bin/bash
# Build plungeFoam, the OpenFOAM fluid participant (openfoam/plungeFoam, docs/openfoam.md),
# with wmake against Debian's OpenFOAM v1912 (the route of ../shared/notes/openfoam-peer.md
# §5): Debian ships the libraries but no headers and no wmake, so they come from the
# matching Debian source package, downloaded once (45 MB) with a private apt
# configuration (the system's sources are left alone). No OpenFOAM library is rebuilt.
#
# usage: scripts/openfoam-build.sh            prints the path of the built plungeFoam
# env:   PLUNGE_OPENFOAM_SRC  where the source tree is kept (default target/openfoam/src)
#        OPENFOAM_INSTALL=1   apt-get install openfoam if it is missing (needs root)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$root/target/openfoam"
src_parent="${PLUNGE_OPENFOAM_SRC:-$work/src}"
version=1912.200626
mkdir -p "$work" "$src_parent"
log="$work/build.log"
: > "$log"

if ! command -v blockMesh >/dev/null || [ ! -e /usr/lib/libfiniteVolume.so ]; then
    if [ "${OPENFOAM_INSTALL:-0}" = 1 ]; then
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q openfoam >> "$log" 2>&1 \
            || { apt-get update >> "$log" 2>&1 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q openfoam >> "$log" 2>&1; }
    else
        echo "openfoam-build: Debian's OpenFOAM is not installed: apt-get install openfoam (or OPENFOAM_INSTALL=1)" >&2
        exit 2
    fi
fi
have=$(dpkg-query -W -f='${Version}' openfoam 2>/dev/null || true)
case "$have" in
    $version*) ;;
    *) echo "openfoam-build: installed openfoam is '$have'; the headers fetched are $version" >&2; exit 2 ;;
esac

tree="$src_parent/openfoam-OpenFOAM-v$version"
if [ ! -d "$tree/src/finiteVolume" ]; then
    # apt-get source wants dpkg-dev's tools at hand on some setups; a fresh CI machine gets them.
    if ! command -v dpkg-source >/dev/null && [ "${OPENFOAM_INSTALL:-0}" = 1 ]; then
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends dpkg-dev >> "$log" 2>&1 || true
    fi
    apt_dir="$work/apt"
    mkdir -p "$apt_dir/etc" "$apt_dir/lists/partial"
    cat > "$apt_dir/etc/src.sources" <<SRC
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
    O="-o Dir::Etc::SourceList=/dev/null -o Dir::Etc::SourceParts=$apt_dir/etc -o Dir::State::Lists=$apt_dir/lists"
    ( cd "$src_parent" && apt-get $O update >> "$log" 2>&1 && apt-get $O source --download-only openfoam >> "$log" 2>&1 )
    tar -C "$src_parent" -xjf "$src_parent/openfoam_$version.orig.tar.bz2" \
        "openfoam-OpenFOAM-v$version/etc" "openfoam-OpenFOAM-v$version/wmake" \
        "openfoam-OpenFOAM-v$version/bin" "openfoam-OpenFOAM-v$version/src/OpenFOAM" \
        "openfoam-OpenFOAM-v$version/src/OSspecific" "openfoam-OpenFOAM-v$version/src/finiteVolume" \
        "openfoam-OpenFOAM-v$version/src/meshTools"
fi

# The link library the solver calls (C ABI, link-c).
# The whole workspace, as CI builds it (a subset would unify features anew and rebuild).
( cd "$root" && cargo build --release -q --workspace >> "$log" 2>&1 )

set +eu
. "$tree/etc/bashrc" WM_COMPILER_TYPE=system WM_MPLIB=SYSTEMOPENMPI >> "$log" 2>&1
set -eu
export FOAM_USER_APPBIN="$work/bin" FOAM_USER_LIBBIN="$work/lib"
export PLUNGE_LINK_DIR="$root/link-c" PLUNGE_LINK_LIB="$root/target/release"
mkdir -p "$FOAM_USER_APPBIN"
if [ ! -x "$WM_DIR/platforms/$WM_ARCH$WM_COMPILER/wmkdepend" ] && [ ! -x "$WM_DIR/platforms/${WM_ARCH}${WM_COMPILER}/wmkdep" ]; then
    ( cd "$WM_DIR/src" && ./Allmake ) >> "$log" 2>&1
fi
for d in OpenFOAM OSspecific/POSIX finiteVolume meshTools; do
    [ -d "$FOAM_SRC/$d/lnInclude" ] || wmakeLnInclude -u "$FOAM_SRC/$d" >> "$log" 2>&1
done
# A copy outside the repository (wmake writes its objects next to the sources); files
# only replaced when the repository's are newer, so wmake rebuilds only what changed.
mkdir -p "$work/plungeFoam"
cp -ru "$root/openfoam/plungeFoam/." "$work/plungeFoam/"
if ! ( cd "$work/plungeFoam" && wmake ) >> "$log" 2>&1; then
    grep -E "error|Error" "$log" | head -40 >&2
    echo "openfoam-build: wmake failed; the whole log is $log" >&2
    exit 1
fi
echo "$FOAM_USER_APPBIN/plungeFoam"
