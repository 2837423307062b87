#!/bin/sh
# SPDX-License-Identifier: AGPL-3.0-or-later
# wood3dd end to end in the QEMU guest (run by guest_init.sh):
#   daemon_guest.sh BACKEND DEVICE OUT      (GPIOSIM = the gpio-sim chip's sysfs dir,
#                                            WIDTH = the frame width, default 640)
# The pedal is gpio-sim line 0 (pull-up bias, active low), the microtome
# gpio-sim line 1; the camera BACKEND (libcamera or v4l2) on DEVICE. Plays
# PRESSES bouncy presses on the pedal's pull file, watches the microtome
# line's value file, waits until the daemon has stored PRESSES sections,
# finishes the session through the control API and writes OUT/verdict.json;
# OUT/data is the daemon's data directory (checked on the host by
# tests/daemon/check_session.py).
backend=$1
device=$2
out=$3
presses=${PRESSES:-10}
chip=$(basename "$GPIOSIM")
mkdir -p "$out/data"
cat > "$out/wood3dd.toml" <<EOF
[storage]
data_dir = "$out/data"
[camera]
backend = "$backend"
device = "$device"
width = ${WIDTH:-640}
height = 480
exposure_us = 248640   # Table I (vivid has no exposure control: declared not applied)
capture_timeout_ms = 5000
[gpio]
backend = "libgpiod"
chip = "$chip"
pedal_line = 0
microtome_line = 1
step_complete_line = -1
pedal_active_low = true
pedal_bias = "pull-up"
step_pulse_ms = 20
settle_ms = 50
[pipeline]
enabled = false
[control]
port = 0
[sim]
clock = "real"
[sim.session]
open_at_launch = true
id = "guest-$backend"
EOF
pull=$GPIOSIM/sim_gpio0/pull
echo pull-up > "$pull"
/w3d/gpio_sim_tool watch "$GPIOSIM/sim_gpio1/value" 120 > "$out/pulses.json" &
watcher=$!
echo $watcher > "$out/watcher.pid"
/w3d/wood3dd --config "$out/wood3dd.toml" > "$out/wood3dd.log" 2>&1 &
daemon=$!
echo $daemon > "$out/wood3dd.pid"
# Polls the daemon's status every 0.1 s until it matches the extended regex
# $1, at most $2 polls, while the daemon lives; $i: the polls taken.
wait_status() {
  i=0
  until /w3d/wood3d ctl status --data-dir "$out/data" 2>/dev/null | grep -Eq "$1"; do
    i=$((i + 1))
    [ $i -gt "$2" ] && break
    kill -0 $daemon 2>/dev/null || break
    sleep 0.1
  done
}
# Armed when the control API answers with an open session.
wait_status '"armed"' 300
echo "armed after $i polls"
t0=$(cut -d' ' -f1 /proc/uptime)
# INTERVAL_MS between presses, held 150 ms, 4 bounce toggles in 3 ms per transition.
/w3d/gpio_sim_tool press "$pull" "$presses" "${INTERVAL_MS:-1000}" 150 4 3
press_rc=$?
wait_status "\"sections\": ?$presses[^0-9]" 200
t1=$(cut -d' ' -f1 /proc/uptime)
/w3d/wood3d ctl status --data-dir "$out/data" > "$out/status.json" 2>&1
/w3d/wood3d ctl finish --data-dir "$out/data" > "$out/finish.json" 2>&1
# Finished, it exits by itself; SIGTERM after 10 s, SIGKILL after 15 s.
i=0
while kill -0 $daemon 2>/dev/null && [ $i -lt 150 ]; do
  i=$((i + 1))
  [ $i -eq 100 ] && kill -TERM $daemon
  sleep 0.1
done
kill -0 $daemon 2>/dev/null && { echo "wood3dd did not exit: SIGKILL"; kill -KILL $daemon; }
wait $daemon
daemon_rc=$?
kill -TERM $watcher
wait $watcher
rm -f "$out"/*.pid
cat "$out/wood3dd.log"
cat > "$out/verdict.json" <<EOF
{"backend": "$backend", "device": "$device", "presses_played": $presses, "press_rc": $press_rc,
 "daemon_rc": $daemon_rc, "pulses_ms": $(cat "$out/pulses.json" 2>/dev/null || echo null),
 "presses_to_stored_s": $(echo "$t0 $t1" | awk '{printf "%.2f", $2 - $1}')}
EOF
cat "$out/verdict.json"
