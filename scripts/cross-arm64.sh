#!/usr/bin/env bash
# The arm64 cross build (docs/arm64.md): makes (or reuses) an arm64 sysroot of
# Debian 12's -dev packages under ~/.cache/wood3d-arm64/, configures
# build-arm64/ with cmake/toolchain-aarch64.cmake, builds it with -Werror and
# runs the unit suites that need no kernel device under qemu-user (ctest).
#   bash scripts/cross-arm64.sh [--no-test] [extra cmake arguments]
# WOOD3D_ARM64_BUILD_DIR changes the build folder, WOOD3D_ARM64_CACHE the cache.
set -euo pipefail
cd "$(dirname "$0")/.."
run_tests=1
if [ "${1:-}" = --no-test ]; then run_tests=0; shift; fi

bash scripts/install-deps.sh --arm64

# What the build links or includes, for arm64. The list (and this script's
# sysroot recipe version) names the cached sysroot, so a change makes a new one.
sysroot_packages=(
  libc6-dev libstdc++-12-dev
  libopencv-dev libtet1.5-dev nlohmann-json3-dev libcli11-dev libcpp-httplib-dev
  libsystemd-dev libtomlplusplus-dev zlib1g-dev libbz2-dev
  libcamera-dev libv4l-dev libjpeg-dev libgpiod-dev
  libgtest-dev
)
recipe=2
cache=${WOOD3D_ARM64_CACHE:-$HOME/.cache/wood3d-arm64}
key=$(printf '%s\n' "recipe $recipe" "${sysroot_packages[@]}" | sha256sum | cut -c1-16)
# One path whatever the key (the key is in its stamp file): the sysroot's path
# is in every compile command, so a fixed one keeps ccache's hits across a
# change of the package list for what the change does not touch.
sysroot=$cache/sysroot

# Turns every absolute symbolic link of the sysroot into a relative one inside
# it, so that neither the linker nor qemu follows one out to the host's files.
relativise_links() {
  local root=$1 link target
  while IFS= read -r -d '' link; do
    target=$(readlink "$link")
    ln -sfn "$(realpath -m -s --relative-to="$(dirname "$link")" "$root$target")" "$link"
  done < <(find "$root" -path "$root/dev" -prune -o -type l -lname '/*' -print0)
}

# The links Debian's update-alternatives makes at configure time (which
# --variant=extract never reaches): BLAS and LAPACK, which OpenCV links.
make_alternatives() {
  local lib=$1/usr/lib/aarch64-linux-gnu name dir
  for name in libblas.so.3 liblapack.so.3; do
    [ -e "$lib/$name" ] && continue
    for dir in openblas-pthread blas lapack atlas; do
      if [ -e "$lib/$dir/$name" ]; then ln -sfn "$dir/$name" "$lib/$name"; break; fi
    done
    [ -e "$lib/$name" ] || { echo "cross-arm64: no provider of $name in the sysroot" >&2; exit 1; }
  done
}

# The dpkg database that --variant=extract leaves empty, for dpkg-shlibdeps
# (scripts/package.sh --sysroot): each extracted package "installed" in
# var/lib/dpkg/status, its shlibs and symbols files in info/, and its file list
# in info/<package>.list, each path twice: as in the package, and as
# dpkg-shlibdeps asks for it (with the sysroot's path in front, as found
# through its -l directories).
make_dpkg_database() {
  local root=$1 final=$2 deb name ctl fields
  local db=$root/var/lib/dpkg
  ctl=$(mktemp -d)
  echo 1 > "$db/info/format"  # info files named <package>:<arch> for Multi-Arch: same
  for deb in "$root"/var/cache/apt/archives/*.deb; do
    fields=$(dpkg-deb -f "$deb")
    name=$(sed -n 's/^Package: //p' <<<"$fields")
    if grep -qx 'Multi-Arch: same' <<<"$fields"; then name=$name:$(sed -n 's/^Architecture: //p' <<<"$fields"); fi
    printf '%s\nStatus: install ok installed\n\n' "$fields" >> "$db/status"
    rm -rf "$ctl"/* && dpkg-deb -e "$deb" "$ctl"
    for f in shlibs symbols; do [ -f "$ctl/$f" ] && cp "$ctl/$f" "$db/info/$name.$f"; done
    dpkg-deb --fsys-tarfile "$deb" | tar -t | sed -e 's|^\./|/|' -e 's|/$||' -e 's|^$|/.|' |
      awk -v p="$final" '{ print; if ($0 != "/.") print p $0 }' > "$db/info/$name.list"
  done
  rm -rf "$ctl"
}

make_sysroot() {
  local tmp=$cache/sysroot.tmp.$$
  rm -rf "$tmp" "$sysroot"
  mkdir -p "$cache"
  echo "cross-arm64: making the arm64 sysroot $sysroot"
  # --skip=cleanup/apt/cache keeps the downloaded packages for the database.
  mmdebstrap --quiet --arch=arm64 --variant=extract --skip=cleanup/apt/cache \
    --include="$(IFS=,; echo "${sysroot_packages[*]}")" bookworm "$tmp"
  make_alternatives "$tmp"
  relativise_links "$tmp"
  make_dpkg_database "$tmp" "$sysroot"
  rm -rf "$tmp/var/cache/apt/archives" "$tmp/var/lib/apt/lists"
  echo "$key" > "$tmp/.wood3d-sysroot-key"
  mv "$tmp" "$sysroot"
}

if [ "$(cat "$sysroot/.wood3d-sysroot-key" 2>/dev/null)" != "$key" ]; then
  start=$SECONDS
  make_sysroot
  echo "cross-arm64: sysroot made in $((SECONDS - start)) s ($(du -sh "$sysroot" | cut -f1))"
else
  echo "cross-arm64: reusing the sysroot $sysroot"
fi

# ccache as scripts/build.sh uses it: the same cache, shared between clones.
build=${WOOD3D_ARM64_BUILD_DIR:-build-arm64}
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
  export CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
# The systemd unit and udev rule directories of the package: Debian 12's, as
# the host (the same release as the sysroot) says them; the sysroot has no
# systemd.pc or udev.pc (they come with systemd and udev, not -dev packages).
dirs=()
unitdir=$(pkg-config --variable=systemdsystemunitdir systemd 2>/dev/null || true)
udevdir=$(pkg-config --variable=udevdir udev 2>/dev/null || true)
[ -n "$unitdir" ] && dirs+=("-DWOOD3D_SYSTEMD_UNITDIR=$unitdir")
[ -n "$udevdir" ] && dirs+=("-DWOOD3D_UDEV_RULESDIR=$udevdir/rules.d")
export WOOD3D_SYSROOT=$sysroot
cmake -S . -B "$build" "${launcher[@]}" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWOOD3D_WERROR=ON \
  -DCMAKE_TOOLCHAIN_FILE="$PWD/cmake/toolchain-aarch64.cmake" -DWOOD3D_SYSROOT="$sysroot" \
  -DWOOD3D_BUILD_BENCH=OFF "${dirs[@]}" "$@" >/dev/null
# The layers run under qemu-user in CI, and anatomy (its vectorised loops on
# NEON; ~20 s emulated). WOOD3D_ARM64_SUITES="all" builds and runs every
# suite: pipeline, mesh, cli and daemon too, which take tens of minutes
# emulated and are run by hand; docs/arm64.md.
suites=${WOOD3D_ARM64_SUITES:-base_hal_tests sim_tests acquisition_tests conformance_tests libcamera_tests v4l2_tests gpiod_tests anatomy_tests}
targets=(wood3d wood3dd)
if [ "$suites" != all ]; then
  # A backend's suite exists where its library was found in the sysroot.
  known=$(cmake --build "$build" --target help 2>/dev/null | sed -n 's/^\([A-Za-z0-9_]*\): .*/\1/p')
  for s in $suites; do grep -qx "$s" <<<"$known" && targets+=("$s"); done
fi
start=$SECONDS
if [ "$suites" = all ]; then nice -n 10 cmake --build "$build" -j2
else nice -n 10 cmake --build "$build" -j2 --target "${targets[@]}"; fi
echo "cross-arm64: built ${targets[*]} in $((SECONDS - start)) s"
[ $run_tests -eq 1 ] || exit 0

# The unit suites under qemu-user: every test but the scripted end-to-end ones
# (label "script": they drive the programs with host tools beside them) and
# the QEMU guest's (an amd64 guest; not registered in a cross build).
start=$SECONDS
if [ "$suites" = all ]; then
  ctest --test-dir "$build" -j2 --output-on-failure --timeout 900 -LE script
else
  ctest --test-dir "$build" -j2 --output-on-failure --timeout 900 -L "^($(echo "${targets[@]:2}" | tr ' ' '|'))\$"
fi
echo "cross-arm64: unit suites (${suites}) under qemu-user passed in $((SECONDS - start)) s"

# The same simulated sections, byte for byte, as the host's build writes (when
# there is one: scripts/test.sh, before this in .ci/run, makes it).
host_build=${WOOD3D_BUILD_DIR:-build}
host_wood3d=$(find "$host_build" -maxdepth 2 -name wood3d -type f -perm -u+x 2>/dev/null | head -1 || true)  # none: skipped, not an error
if [ -n "$host_wood3d" ]; then
  bash tests/arm64/compare_simulate.sh "$host_wood3d" "$build/tests/run/wood3d"
else
  echo "cross-arm64: no host build in $host_build: the cross-architecture comparison is skipped"
fi
