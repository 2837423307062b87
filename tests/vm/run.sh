#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# The real backends on kernel virtual devices, in a QEMU guest (TCG):
#   vivid (V4L2 capture), vimc (libcamera's vimc pipeline) and gpio-sim.
#
#   bash tests/vm/run.sh [--build-dir DIR] [--out DIR] [--no-verdict]
#
# 1. Fetches Debian's kernel image, its headers and linux-source-6.1, all of
#    one version, with apt-get download into $WOOD3D_VM_CACHE
#    (default ~/.cache/wood3d-vm), and builds vimc and gpio-sim out of tree
#    (Debian does not enable them); gpio-sim gets the IRQ simulator compiled
#    in. All of it is cached per kernel version.
# 2. Builds an initramfs: busybox-static, the modules and their dependencies,
#    the test binaries of DIR (default build) and exactly the shared
#    libraries ldd says they need, libcamera's IPA modules, systemd-udevd.
# 3. Boots it (qemu-system-x86_64 -accel tcg; KVM hangs here) and runs
#    tests/vm/guest_init.sh there: the conformance suites on sim, vivid,
#    vimc and gpio-sim, a deliberately broken debounce, and wood3dd end to
#    end on gpio-sim + vimc (libcamera) and gpio-sim + vivid (V4L2).
# 4. The guest writes its results as a tar straight onto a virtio disk (a
#    raw image file here); they land in OUT/results (OUT default DIR/vm):
#    conformance.xml, broken_debounce.xml, daemon-*/, the logs and timings.
#
# Exit: 0 when every result came back and passed (with --no-verdict: when
# the results came back at all; ctest then judges each case), 1 on a
# failure, 77 when the guest cannot be had here (the reason on stdout,
# starting "SKIPPED:").
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
build=$repo/build
out=
verdict=1
while [ $# -gt 0 ]; do
  case $1 in
    --build-dir) build=$(cd "$2" && pwd); shift 2 ;;
    --out) out=$2; shift 2 ;;
    --no-verdict) verdict=0; shift ;;
    *) echo "run.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
out=${out:-$build/vm}
cache=${WOOD3D_VM_CACHE:-$HOME/.cache/wood3d-vm}
mkdir -p "$cache" "$out"
rm -rf "$out/results" "$out/status" "$out/timing"  # never judge a stale run
t0=$(date +%s.%N)
log() { printf 'vm: %s\n' "$*" >&2; }
skip() {
  echo "SKIPPED: $*"
  printf 'SKIPPED: %s\n' "$*" > "$out/status"
  exit 77
}
elapsed() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$1" "$(date +%s.%N)"; }

for tool in qemu-system-x86_64 busybox cpio depmod modprobe apt-get dpkg-deb make gcc; do
  command -v "$tool" >/dev/null || skip "'$tool' is not installed (bash scripts/install-deps.sh installs it)"
done
[ -x /lib/systemd/systemd-udevd ] || skip "systemd-udevd is not installed (package udev)"
for bin in conformance_tests; do
  [ -x "$build/tests/$bin" ] || skip "$build/tests/$bin is not built"
done
[ -x "$build/daemon/wood3dd" ] || skip "$build/daemon/wood3dd is not built"

# --- 1. the kernel, its headers and sources, one version --------------------
# The candidate of linux-image-amd64 names the ABI (6.1.0-NN) and the version
# (6.1.NNN-N); WOOD3D_VM_KERNEL=ABI=VERSION pins one. A cache that has a
# complete kernel is used as it is, without asking apt.
pick_kernel() {
  if [ -n "${WOOD3D_VM_KERNEL:-}" ]; then echo "$WOOD3D_VM_KERNEL"; return; fi
  local ver dep
  ver=$(apt-cache policy linux-image-amd64 2>/dev/null | awk '/Candidate:/ {print $2}')
  if [ -z "$ver" ] || [ "$ver" = "(none)" ]; then
    apt-get update -qq >/dev/null 2>&1 || true
    ver=$(apt-cache policy linux-image-amd64 2>/dev/null | awk '/Candidate:/ {print $2}')
  fi
  [ -n "$ver" ] && [ "$ver" != "(none)" ] || return 1
  dep=$(apt-cache show "linux-image-amd64=$ver" | sed -n 's/^Depends: linux-image-\([0-9.]*-[0-9]*\)-amd64.*/\1/p' | head -1)
  [ -n "$dep" ] || return 1
  echo "$dep=$ver"
}
kernel=""
for ready in "$cache"/kernel-*/ready; do
  [ -e "$ready" ] && kernel=$(cat "$ready")
done
if [ -z "$kernel" ] || [ -n "${WOOD3D_VM_KERNEL:-}" ]; then
  kernel=$(pick_kernel) || skip "apt knows no linux-image-amd64 candidate (no package lists, no network?)"
fi
abi=${kernel%%=*}
kver=${kernel#*=}
kdir=$cache/kernel-$abi
uname_r=$abi-amd64
root=$kdir/root
if [ ! -e "$kdir/ready" ]; then
  log "fetching linux $uname_r ($kver)"
  rm -rf "$kdir" && mkdir -p "$kdir/debs"
  (cd "$kdir/debs" && apt-get download -q \
      "linux-image-$uname_r=$kver" "linux-headers-$uname_r=$kver" "linux-headers-$abi-common=$kver" \
      "linux-kbuild-6.1=$kver" "linux-source-6.1=$kver" >"$kdir/download.log" 2>&1) ||
    skip "apt-get download of the linux $kver packages failed: $(grep -E '^(E|W):' "$kdir/download.log" | head -2 | tr '\n' ' ')"
  mkdir -p "$root" "$kdir/src"
  for d in "$kdir"/debs/linux-image-* "$kdir"/debs/linux-headers-* "$kdir"/debs/linux-kbuild-*; do
    dpkg-deb -x "$d" "$root"
  done
  # The headers' Makefile includes the common tree by its absolute path.
  sed -i "s#include /usr/src/#include $root/usr/src/#" "$root/usr/src/linux-headers-$uname_r/Makefile"
  dpkg-deb --fsys-tarfile "$kdir"/debs/linux-source-6.1_*.deb | tar -xO ./usr/src/linux-source-6.1.tar.xz | xz -dc |
    tar -x -C "$kdir/src" linux-source-6.1/drivers/media/test-drivers/vimc linux-source-6.1/drivers/gpio/gpio-sim.c \
      linux-source-6.1/drivers/gpio/gpiolib.h linux-source-6.1/kernel/irq/irq_sim.c
  rm -f "$kdir"/debs/linux-source-6.1_*.deb "$kdir"/debs/linux-headers-* "$kdir"/debs/linux-kbuild-*

  # vimc and gpio-sim, out of tree. irq_sim.c calls irq_to_desc, which this
  # kernel does not export: generic_handle_irq does the same lookup.
  log "building vimc and gpio-sim"
  m=$kdir/modules && mkdir -p "$m"
  s=$kdir/src/linux-source-6.1
  cp "$s"/drivers/media/test-drivers/vimc/*.[ch] "$m/"
  cp "$s/drivers/gpio/gpio-sim.c" "$m/gpio-sim-main.c"
  cp "$s/drivers/gpio/gpiolib.h" "$m/"
  sed 's/handle_simple_irq(irq_to_desc(irqnum));/generic_handle_irq(irqnum);/' "$s/kernel/irq/irq_sim.c" > "$m/irq_sim.c"
  grep -q 'generic_handle_irq(irqnum)' "$m/irq_sim.c" || { echo "vm: irq_sim.c: the irq_to_desc call was not found" >&2; exit 1; }
  cat > "$m/Kbuild" <<'EOF'
obj-m := vimc.o gpio-sim.o
vimc-y := vimc-core.o vimc-common.o vimc-streamer.o vimc-capture.o vimc-debayer.o vimc-scaler.o vimc-sensor.o vimc-lens.o
gpio-sim-y := gpio-sim-main.o irq_sim.o
EOF
  make -C "$root/usr/src/linux-headers-$uname_r" M="$m" -j2 modules >"$kdir/modules.log" 2>&1 ||
    { tail -20 "$kdir/modules.log" >&2; echo "vm: building the modules failed ($kdir/modules.log)" >&2; exit 1; }
  mkdir -p "$root/lib/modules/$uname_r/extra"
  cp "$m/vimc.ko" "$m/gpio-sim.ko" "$root/lib/modules/$uname_r/extra/"
  depmod -b "$root" "$uname_r"
  echo "$kernel" > "$kdir/ready"
  log "kernel ready in $(elapsed "$t0") s"
fi

# --- 2. the initramfs ---------------------------------------------------------
ird=$out/initramfs
rm -rf "$ird" && mkdir -p "$ird"/{bin,sbin,etc,proc,sys,dev,tmp,run,mnt,lib/modules,out,w3d}
cp /bin/busybox "$ird/bin/busybox"
for a in $(/bin/busybox --list); do [ -e "$ird/bin/$a" ] || ln -s busybox "$ird/bin/$a"; done
: > "$ird/etc/modules.order"
for mod in virtio_pci virtio_blk vivid vimc gpio-sim; do
  modprobe -d "$root" -S "$uname_r" --show-depends "$mod" | awk '$1 == "insmod" {print $2}' | while read -r ko; do
    base=$(basename "$ko")
    grep -qx "$base" "$ird/etc/modules.order" && continue
    cp "$ko" "$ird/lib/modules/$base"
    echo "$base" >> "$ird/etc/modules.order"
  done
done

# Binaries, libcamera's IPA modules and proxies, udev; then every library
# ldd names for them, at the same path.
bins=("$build/tests/conformance_tests" "$build/daemon/wood3dd" "$build/cli/wood3d" /lib/systemd/systemd-udevd /bin/udevadm)
cp "$build/tests/conformance_tests" "$build/daemon/wood3dd" "$build/cli/wood3d" "$ird/w3d/"
[ -x "$build/tests/vm/gpio_sim_tool" ] && { cp "$build/tests/vm/gpio_sim_tool" "$ird/w3d/"; bins+=("$build/tests/vm/gpio_sim_tool"); }
mkdir -p "$ird/lib/systemd" "$ird/usr/bin"
cp /lib/systemd/systemd-udevd "$ird/lib/systemd/"
cp /bin/udevadm "$ird/usr/bin/udevadm"
libcam=/usr/lib/x86_64-linux-gnu/libcamera
if [ -f "$libcam/ipa_vimc.so" ]; then
  mkdir -p "$ird$libcam" "$ird/usr/share/libcamera/ipa"
  cp "$libcam/ipa_vimc.so" "$libcam/ipa_vimc.so.sign" "$libcam/vimc_ipa_proxy" "$ird$libcam/"
  cp -a /usr/share/libcamera/ipa/vimc "$ird/usr/share/libcamera/ipa/"
  bins+=("$libcam/ipa_vimc.so" "$libcam/vimc_ipa_proxy")
fi
mkdir -p "$ird/lib/udev/rules.d" "$ird/etc/udev"
cp /lib/udev/rules.d/50-udev-default.rules "$ird/lib/udev/rules.d/" 2>/dev/null || true
for b in "${bins[@]}"; do
  ldd "$b" 2>/dev/null | awk '/=> \// {print $3} /^\t\/lib64/ {print $1}'
done | sort -u | while read -r lib; do
  mkdir -p "$ird$(dirname "$lib")"
  cp -L "$lib" "$ird$lib"
done
mkdir -p "$ird/lib64"
cp -L /lib64/ld-linux-x86-64.so.2 "$ird/lib64/"
echo "root:x:0:0:root:/:/bin/sh" > "$ird/etc/passwd"
printf 'root:x:0:\nvideo:x:44:\n' > "$ird/etc/group"
cp "$here/guest_init.sh" "$ird/init" && chmod +x "$ird/init"
cp "$here/daemon_guest.sh" "$ird/w3d/" 2>/dev/null || true
cp "$repo/config/sim.toml" "$ird/w3d/sim.toml"
(cd "$ird" && find . | cpio -o -H newc --quiet) > "$out/initramfs.cpio"
log "initramfs: $(du -m "$out/initramfs.cpio" | cut -f1) MiB, $(wc -l < "$ird/etc/modules.order") modules, built in $(elapsed "$t0") s"

# --- 3. boot ----------------------------------------------------------------
rm -f "$out/console.log" "$out/results.img"
truncate -s 256M "$out/results.img"
t1=$(date +%s.%N)
limit=${WOOD3D_VM_TIMEOUT:-270}
set +e
timeout "$limit" qemu-system-x86_64 -accel tcg -cpu max -smp 2 -m 2048 -display none -monitor none -no-reboot \
  -kernel "$root/boot/vmlinuz-$uname_r" -initrd "$out/initramfs.cpio" \
  -append "console=ttyS0 panic=-1 quiet loglevel=4 rdinit=/init" \
  -drive "file=$out/results.img,format=raw,if=virtio" \
  -serial "file:$out/console.log" </dev/null
qrc=$?
set -e
boot=$(elapsed "$t1")
log "guest ran $boot s wall time (qemu exit $qrc)"
[ $qrc -eq 124 ] && { echo "vm: the guest did not finish within $limit s; the console's end:" >&2; tail -30 "$out/console.log" >&2; }

# --- 4. results ---------------------------------------------------------------
rm -rf "$out/results"
mkdir -p "$out/results"
if ! tar -x -f "$out/results.img" -C "$out/results" 2>/dev/null || [ ! -e "$out/results/done" ]; then
  echo "vm: no results came back from the guest; the console's end:" >&2
  tail -40 "$out/console.log" >&2
  echo "FAILED: no results from the guest (qemu exit $qrc); see $out/console.log" > "$out/status"
  exit 1
fi
rm -f "$out/results.img"
echo "guest_wall_s=$boot total_wall_s=$(elapsed "$t0") kernel=$kernel" > "$out/timing"
cat "$out/results/timings" 2>/dev/null >> "$out/timing" || true
echo "RAN: $(cat "$out/timing" | tr '\n' ' ')" > "$out/status"
log "$(cat "$out/status")"
python3 "$here/check_results.py" --summary "$out/results" || { [ $verdict -eq 0 ] || exit 1; }
exit 0
