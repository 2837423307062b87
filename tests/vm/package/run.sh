#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# The Debian package installed and run under systemd in a QEMU guest:
#
#   bash tests/vm/package/run.sh --deb FILE [--out DIR] [--tool GPIO_SIM_TOOL]
#
# 1. A Debian 12 root file system made by mmdebstrap (systemd as PID 1,
#    udev, and every package the .deb Depends on, so that `apt install
#    ./wood3d_*.deb` works offline in the guest), as an ext4 image cached
#    under $WOOD3D_VM_CACHE (default ~/.cache/wood3d-vm)/rootfs-<key>, the key
#    being the hash of the Depends and of this script's package list. The
#    kernel is the one tests/vm/run.sh fetched into the same cache.
# 2. A small initramfs (busybox, virtio and ext4 modules) that mounts the
#    image and hands over to systemd; the image is used with -snapshot, so
#    the cache is never written.
# 3. The .deb and guest.sh go in on a second virtio disk (a tar), the
#    results come back on a third; guest.sh runs as a systemd service
#    (wood3d-guest-test.service, enabled in the image) and powers off.
#
# Exit: 0 when the guest's checks all passed, 1 on a failure, 77 when the
# guest cannot be had here (reason on stdout, starting "SKIPPED:").
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
deb=
out=
gpio_tool=
while [ $# -gt 0 ]; do
  case $1 in
    --deb) deb=$(realpath "$2"); shift 2 ;;
    --out) out=$2; shift 2 ;;
    --tool) gpio_tool=$(realpath "$2"); shift 2 ;;
    *) echo "package/run.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
cache=${WOOD3D_VM_CACHE:-$HOME/.cache/wood3d-vm}
out=${out:-$PWD/vm-package}
mkdir -p "$out"
rm -rf "$out/results" "$out/status"
t0=$(date +%s.%N)
log() { printf 'vm-package: %s\n' "$*" >&2; }
skip() { echo "SKIPPED: $*"; printf 'SKIPPED: %s\n' "$*" > "$out/status"; exit 77; }
elapsed() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$1" "$(date +%s.%N)"; }

[ -n "$deb" ] && [ -f "$deb" ] || skip "no package to install (--deb; bash scripts/package.sh builds it)"
for tool in qemu-system-x86_64 mmdebstrap mke2fs busybox cpio modprobe dpkg-deb; do
  command -v "$tool" >/dev/null || skip "'$tool' is not installed (bash scripts/install-deps.sh installs it)"
done
kernel=
for ready in "$cache"/kernel-*/ready; do [ -e "$ready" ] && kernel=$(cat "$ready"); done
[ -n "$kernel" ] || skip "no kernel in $cache (tests/vm/run.sh fetches it: the vm.guest test runs first)"
abi=${kernel%%=*}
uname_r=$abi-amd64
kroot=$cache/kernel-$abi/root

# --- 1. the root file system -------------------------------------------------
# Depends without versions; the guest's own tools beside them.
depends=$(dpkg-deb -f "$deb" Depends | sed 's/([^)]*)//g; s/ //g')
extra="systemd,systemd-sysv,udev,dbus,procps,libcamera-ipa,kmod"
key=$(printf '%s\n%s\n%s\n' "$depends" "$extra" "$uname_r" | sha256sum | cut -c1-12)
rdir=$cache/rootfs-$key
if [ ! -e "$rdir/ready" ]; then
  log "building the Debian 12 root file system ($rdir)"
  rm -rf "$rdir" && mkdir -p "$rdir"
  t1=$(date +%s.%N)
  # The host's suites (updates, security), so that the libraries are the
  # versions the package was built against.
  mmdebstrap --variant=apt --include="$extra,$depends" \
    --customize-hook='echo wood3d-guest > "$1/etc/hostname"' \
    --customize-hook="mkdir -p \"\$1/lib/modules\" && cp -a '$kroot/lib/modules/$uname_r' \"\$1/lib/modules/\"" \
    --customize-hook="cp '$here/wood3d-guest-test.service' \"\$1/etc/systemd/system/\" && mkdir -p \"\$1/etc/systemd/system/multi-user.target.wants\" && ln -s /etc/systemd/system/wood3d-guest-test.service \"\$1/etc/systemd/system/multi-user.target.wants/\"" \
    --customize-hook='rm -f "$1"/etc/systemd/system/getty.target.wants/* "$1"/etc/systemd/system/timers.target.wants/*' \
    --customize-hook='printf "/dev/vda / ext4 rw,noatime 0 1\n" > "$1/etc/fstab"' \
    bookworm "$rdir/tree" \
    "deb http://deb.debian.org/debian bookworm main" \
    "deb http://deb.debian.org/debian bookworm-updates main" \
    "deb http://deb.debian.org/debian-security bookworm-security main" > "$rdir/mmdebstrap.log" 2>&1 ||
    { tail -20 "$rdir/mmdebstrap.log" >&2; skip "mmdebstrap failed (no network to deb.debian.org?): $rdir/mmdebstrap.log"; }
  mke2fs -q -t ext4 -L wood3d-root -d "$rdir/tree" "$rdir/root.img" 3G
  rm -rf "$rdir/tree"
  echo "$key" > "$rdir/ready"
  log "root file system ready in $(elapsed "$t1") s ($(du -m "$rdir/root.img" | cut -f1) MiB used)"
fi

# --- 2. the initramfs: mount the image, hand over to systemd -----------------
ird=$out/initramfs
rm -rf "$ird" && mkdir -p "$ird"/{bin,dev,proc,sys,newroot,lib/modules}
cp /bin/busybox "$ird/bin/busybox"
for a in sh mount umount insmod switch_root mkdir sleep echo cat; do ln -s busybox "$ird/bin/$a"; done
: > "$ird/modules.order"
for mod in virtio_pci virtio_blk ext4; do
  modprobe -d "$kroot" -S "$uname_r" --show-depends "$mod" | awk '$1 == "insmod" {print $2}' | while read -r ko; do
    b=$(basename "$ko")
    grep -qx "$b" "$ird/modules.order" && continue
    cp "$ko" "$ird/lib/modules/$b" && echo "$b" >> "$ird/modules.order"
  done
done
cat > "$ird/init" <<'INIT'
#!/bin/sh
mount -t proc proc /proc; mount -t sysfs sysfs /sys; mount -t devtmpfs devtmpfs /dev
while read -r m; do insmod "/lib/modules/$m"; done < /modules.order
i=0; while [ ! -b /dev/vda ] && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
mount -t ext4 -o rw /dev/vda /newroot || { echo "initramfs: cannot mount /dev/vda"; exec sh; }
umount /proc /sys; umount /dev
exec switch_root /newroot /sbin/init
INIT
chmod +x "$ird/init"
(cd "$ird" && find . | cpio -o -H newc --quiet) > "$out/initramfs.cpio"

# --- 3. boot ------------------------------------------------------------------
rm -rf "$out/in" && mkdir -p "$out/in"
cp "$deb" "$here/guest.sh" "$out/in/"
[ -n "$gpio_tool" ] && cp "$gpio_tool" "$out/in/gpio_sim_tool"
tar -c -f "$out/in.tar" -C "$out/in" .
rm -f "$out/results.img" && truncate -s 64M "$out/results.img"
# The guest takes 250-270 s on the two shared cores (TCG); the limit is a
# safety net above that, for a loaded machine. Over 300 s (the target) it says so.
limit=${WOOD3D_VM_PACKAGE_TIMEOUT:-480}
t2=$(date +%s.%N)
set +e
timeout "$limit" qemu-system-x86_64 -accel tcg -cpu max -smp 2 -m 2048 -display none -monitor none -no-reboot \
  -kernel "$kroot/boot/vmlinuz-$uname_r" -initrd "$out/initramfs.cpio" \
  -append "console=ttyS0 panic=-1 loglevel=4 rdinit=/init systemd.show_status=0 systemd.mask=serial-getty@ttyS0.service systemd.mask=systemd-logind.service systemd.mask=e2scrub_reap.service systemd.mask=systemd-update-utmp.service systemd.mask=systemd-update-utmp-runlevel.service systemd.mask=systemd-journal-flush.service" \
  -snapshot -drive "file=$rdir/root.img,format=raw,if=virtio" \
  -drive "file=$out/in.tar,format=raw,if=virtio,readonly=on" \
  -drive "file=$out/results.img,format=raw,if=virtio,snapshot=off" \
  -serial "file:$out/console.log" </dev/null
qrc=$?
set -e
boot=$(elapsed "$t2")
log "guest ran $boot s (qemu exit $qrc)"
mkdir -p "$out/results"
if ! tar -x -f "$out/results.img" -C "$out/results" 2>/dev/null || [ ! -e "$out/results/guest.log" ]; then
  echo "vm-package: no results came back; the console's end:" >&2
  tail -40 "$out/console.log" >&2
  echo "FAILED: no results from the guest (qemu exit $qrc)" > "$out/status"
  exit 1
fi
cat "$out/results/guest.log"
echo "guest_wall_s=$boot total_wall_s=$(elapsed "$t0")" | tee "$out/timing"
python3 -c "import sys; sys.exit(float(sys.argv[1]) <= 300)" "$boot" &&
  echo "vm-package: WARNING: the guest took $boot s, over its 300 s target (load: $(cut -d' ' -f1-3 /proc/loadavg))"
if grep -q '^W3D-RESULT: pass' "$out/results/guest.log"; then
  echo "PASSED" > "$out/status"
  exit 0
fi
echo "FAILED: see $out/results/guest.log" > "$out/status"
exit 1
