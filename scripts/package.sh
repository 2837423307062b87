#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# Builds the Debian package wood3d_<version>_<arch>.deb from a build directory
# (CPack's DEB generator over the install rules: cmake/Package.cmake says why
# not debhelper), checks it with lintian and prints where it is.
#
#   bash scripts/package.sh [--build-dir DIR] [--arch ARCH] [--sysroot DIR] [--out DIR] [--no-lintian]
#
# --build-dir  a configured build (default build, or $WOOD3D_BUILD_DIR); it is
#              reconfigured with the prefix /usr (so the unit names /usr/bin) and
#              built: a no-op when it is up to date
# --arch       the Debian architecture (default dpkg --print-architecture)
# --sysroot    a cross build's sysroot (the arm64 one: mmdebstrap --variant=extract
#              of the -dev packages). dpkg-shlibdeps then finds the libraries in
#              DIR/usr/lib/<triplet> and DIR/lib/<triplet>, and the packages that
#              own them and their symbols/shlibs files in DIR/var/lib/dpkg
#              (--admindir); an extract-variant sysroot has no dpkg database, so
#              make one there first: for each .deb of the sysroot,
#              `dpkg-deb -f DEB Package Version Architecture ...` into status and
#              `dpkg-deb -e` (shlibs, symbols) into info/ and `dpkg-deb -c` into
#              info/<pkg>:<arch>.list
# --out        where the .deb goes (default DIR/packages)
# Exit 0 with the package built and lintian without errors.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
build=${WOOD3D_BUILD_DIR:-build}
arch=$(dpkg --print-architecture)
sysroot=
out=
lintian=1
while [ $# -gt 0 ]; do
  case $1 in
    --build-dir) build=$2; shift 2 ;;
    --arch) arch=$2; shift 2 ;;
    --sysroot) sysroot=$(cd "$2" && pwd); shift 2 ;;
    --out) out=$2; shift 2 ;;
    --no-lintian) lintian=0; shift ;;
    *) echo "package.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -f "$build/CMakeCache.txt" ] || { echo "package.sh: $build is not a configured build (bash scripts/build.sh)" >&2; exit 2; }
build=$(cd "$build" && pwd)
out=${out:-$build/packages}
for tool in cpack dpkg-shlibdeps dpkg-deb fakeroot; do
  command -v "$tool" >/dev/null || { echo "package.sh: '$tool' is missing (bash scripts/install-deps.sh)" >&2; exit 2; }
done
t0=$(date +%s.%N)
elapsed() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$1" "$(date +%s.%N)"; }

prefix=$(sed -n 's/^CMAKE_INSTALL_PREFIX:PATH=//p' "$build/CMakeCache.txt")
[ "$prefix" = /usr ] || cmake -DCMAKE_INSTALL_PREFIX=/usr "$build" >/dev/null
cmake --build "$build" -j2 --target wood3dd wood3d
version=$(sed -n 's/^CMAKE_PROJECT_VERSION:STATIC=//p' "$build/CMakeCache.txt")
[ -n "$version" ] || version=$(grep -m1 -o 'project(wood3d VERSION [0-9.]*' CMakeLists.txt | awk '{print $3}')

# The changelog (Debian wants one in every package; a native version, no revision).
mkdir -p "$build/packaging"
date_r=$(git log -1 --format=%cD 2>/dev/null || date -R)
{
  echo "wood3d ($version) unstable; urgency=medium"
  echo
  echo "  * Built from $(git describe --always --dirty 2>/dev/null || echo 'a source tree')."
  echo
  echo " -- wood3d maintainers <wood3d@example.org>  $date_r"
} | gzip -9n > "$build/packaging/changelog.gz"

# Depends: dpkg-shlibdeps over the binaries as installed (stripped).
stage=$build/packaging/stage
rm -rf "$stage"
DESTDIR=$stage cmake --install "$build" --strip >/dev/null
shl=(dpkg-shlibdeps -O --ignore-missing-info)
if [ -n "$sysroot" ]; then
  triplet=$(dpkg-architecture -a"$arch" -qDEB_HOST_MULTIARCH 2>/dev/null)
  shl+=("-l$sysroot/usr/lib/$triplet" "-l$sysroot/lib/$triplet" "--admindir=$sysroot/var/lib/dpkg")
  export DEB_HOST_ARCH=$arch
fi
mkdir -p "$stage/debian" && : > "$stage/debian/control"  # dpkg-shlibdeps wants a debian/control beside
depends=$(cd "$stage" && "${shl[@]}" usr/bin/wood3dd usr/bin/wood3d 2>"$build/packaging/shlibdeps.log" | sed -n 's/^shlibs:Depends=//p') ||
  { cat "$build/packaging/shlibdeps.log" >&2; echo "package.sh: dpkg-shlibdeps failed" >&2; exit 1; }
[ -n "$depends" ] || { cat "$build/packaging/shlibdeps.log" >&2; echo "package.sh: dpkg-shlibdeps found no dependencies" >&2; exit 1; }
# What the maintainer scripts call: useradd/groupadd/usermod (passwd),
# deb-systemd-helper/-invoke (init-system-helpers).
depends="$depends, passwd, init-system-helpers (>= 1.54)"
rm -rf "$stage"

file=wood3d_${version}_${arch}.deb
mkdir -p "$out"
rm -f "$out/$file"
(cd "$build" && fakeroot cpack -G DEB -B "$out" \
   -D CPACK_DEBIAN_PACKAGE_ARCHITECTURE="$arch" -D CPACK_DEBIAN_FILE_NAME="$file" \
   -D CPACK_DEBIAN_PACKAGE_DEPENDS="$depends" -D CPACK_OUTPUT_FILE_PREFIX="$out" >"$build/packaging/cpack.log" 2>&1) ||
  { cat "$build/packaging/cpack.log" >&2; echo "package.sh: cpack failed" >&2; exit 1; }
rm -rf "$out/_CPack_Packages"
[ -f "$out/$file" ] || { cat "$build/packaging/cpack.log" >&2; echo "package.sh: cpack made no $file" >&2; exit 1; }
echo "package.sh: $out/$file ($(du -k "$out/$file" | cut -f1) KiB) in $(elapsed "$t0") s"
echo "package.sh: Depends: $depends"

if [ $lintian -eq 1 ]; then
  command -v lintian >/dev/null || { echo "package.sh: lintian is missing (bash scripts/install-deps.sh)" >&2; exit 2; }
  # Any error fails; the warnings left are explained in docs/bench-setup.md.
  set +e
  lintian --tag-display-limit 0 "$out/$file" > "$out/$file.lintian" 2>&1
  set -e
  cat "$out/$file.lintian"
  if grep -q '^E:' "$out/$file.lintian"; then
    echo "package.sh: lintian reports errors on $file" >&2
    exit 1
  fi
  echo "package.sh: lintian: $(grep -c '^E:' "$out/$file.lintian") errors, $(grep -c '^W:' "$out/$file.lintian") warnings"
fi
echo "$out/$file"
