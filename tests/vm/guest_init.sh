#!/bin/sh
# SPDX-License-Identifier: AGPL-3.0-or-later
# /init of the wood3d test guest (tests/vm/run.sh builds the initramfs):
# loads the virtual devices, runs the conformance suites and the daemon end
# to end on them, writes everything under /out as a tar onto /dev/vda and
# powers off. Never waits for input; every step has a time limit.
export PATH=/bin:/sbin:/usr/bin:/lib/systemd
export WOOD3D_LOG=warning
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mount -t tmpfs tmpfs /tmp
mount -t tmpfs tmpfs /run
mkdir -p /out/logs
ifconfig lo 127.0.0.1 up  # the daemon's control API
up() { cut -d' ' -f1 /proc/uptime; }
stamp() {
  echo "$1=$(up)" >> /out/timings
  echo "W3D: $1 $(up)" > /dev/console
}
stamp boot_s

finish() {
  stamp end_s
  dmesg > /out/logs/dmesg.txt
  touch /out/done
  tar -c -f /dev/vda -C /out . && sync
  echo "W3D: results written"
  poweroff -f
}

# --- devices ------------------------------------------------------------------
# vivid: one instance, video capture only.
while read -r m; do
  case $m in
    vivid.ko) args="n_devs=1 node_types=0x1" ;;
    *) args= ;;
  esac
  insmod "/lib/modules/$m" $args || echo "W3D: insmod $m failed"
done < /etc/modules.order
mount -t configfs configfs /sys/kernel/config
# gpio-sim: one chip, four lines (0 pedal, 1 microtome, 2 and 3 spare).
cfg=/sys/kernel/config/gpio-sim/w3d
mkdir -p $cfg/bank0 && echo 4 > $cfg/bank0/num_lines && echo 1 > $cfg/live
gpiosim=$(ls -d /sys/devices/platform/gpio-sim.*/gpiochip* 2>/dev/null | head -1)
vivid=
for d in /sys/class/video4linux/video*; do
  [ "$(cat "$d/name" 2>/dev/null)" = "vivid-000-vid-cap" ] && vivid=/dev/$(basename "$d")
done
# libcamera enumerates through udev.
systemd-udevd --daemon >/out/logs/udevd.txt 2>&1
udevadm trigger --action=add
udevadm settle --timeout=30
stamp devices_s
{
  echo "gpiosim=$gpiosim"
  echo "vivid=$vivid"
  ls -l /dev/video* /dev/media* /dev/gpiochip* 2>&1
  for d in /sys/class/video4linux/video*; do echo "$d: $(cat "$d/name")"; done
} > /out/logs/devices.txt

# --- conformance ----------------------------------------------------------------
# Every backend at once: sim, v4l2 on vivid, libcamera on vimc (its first
# camera), gpiod on gpio-sim.
(
  export WOOD3D_CONFORMANCE_GPIOSIM=$gpiosim
  [ -n "$vivid" ] && export WOOD3D_CONFORMANCE_V4L2=$vivid
  export WOOD3D_CONFORMANCE_LIBCAMERA=
  export LIBCAMERA_LOG_LEVELS=*:WARN
  timeout 90 /w3d/conformance_tests --gtest_output=xml:/out/conformance.xml > /out/logs/conformance.txt 2>&1
  echo "rc=$?" >> /out/logs/conformance.txt
)
stamp conformance_s
# The same suite with the debounce window set to zero: it must fail.
(
  export WOOD3D_CONFORMANCE_GPIOSIM=$gpiosim WOOD3D_CONFORMANCE_BREAK=debounce
  timeout 30 /w3d/conformance_tests --gtest_filter='Backends/EdgeConformance.EachBouncyPressIsExactlyOnePress/gpiod' \
    --gtest_output=xml:/out/broken_debounce.xml > /out/logs/broken_debounce.txt 2>&1
  echo "rc=$?" >> /out/logs/broken_debounce.txt
)
stamp broken_s

# --- the daemon end to end ---------------------------------------------------
# At most 60 s each; what a timed-out run leaves behind is ended by its pid.
daemon_run() {
  WIDTH=$4 GPIOSIM=$gpiosim timeout 60 sh /w3d/daemon_guest.sh "$1" "$2" "/out/daemon-$3" > "/out/logs/daemon-$3.txt" 2>&1
  echo "rc=$?" >> "/out/logs/daemon-$3.txt"
  for p in /out/daemon-$3/*.pid; do [ -f "$p" ] && kill -KILL "$(cat "$p")" 2>/dev/null; done
  stamp "daemon_$3_s"
}
daemon_run libcamera "" vimc 636  # vimc through libcamera 0.0.3: widths of 636, not 640
[ -n "$vivid" ] && daemon_run v4l2 "$vivid" vivid 640
finish
