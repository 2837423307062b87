#!/bin/sh
# SPDX-License-Identifier: AGPL-3.0-or-later
# In the systemd guest of tests/vm/package/run.sh: installs the package,
# runs the service, checks each point of the package's promise and logs one
# line per check ("W3D: ok ..." / "W3D: FAIL ..."), then writes /root/out as
# a tar onto /dev/vdc and powers off. The last line is W3D-RESULT: pass|fail.
out=/root/out
mkdir -p $out
failed=0
up() { cut -d' ' -f1 /proc/uptime; }
say() { echo "W3D: [$(up)] $*" | tee -a $out/guest.log; }
ok() { say "ok    $*"; }
bad() { say "FAIL  $*"; failed=1; }
check() { # check DESCRIPTION COMMAND...: ok when COMMAND succeeds
  what=$1; shift
  if "$@" >> $out/commands.log 2>&1; then ok "$what"; else bad "$what"; fi
}
finish() {
  [ $failed -eq 0 ] && echo "W3D-RESULT: pass" >> $out/guest.log || echo "W3D-RESULT: fail" >> $out/guest.log
  journalctl -b --no-pager > $out/journal.txt 2>&1
  tar -c -f /dev/vdc -C $out . && sync
  systemctl poweroff --force --force
}
say "booted: systemd $(systemctl --version | head -1 | cut -d' ' -f2) as PID 1 ($(cat /proc/1/comm)), system $(systemctl is-system-running)"
say "boot: $(systemd-analyze time 2>&1 | head -1)"
deb=$(ls /root/in/wood3d_*_amd64.deb)
conf=/etc/wood3d/wood3dd.toml
state=/var/lib/wood3d
export DEBIAN_FRONTEND=noninteractive
# TCG is slow: no man-db index rebuild, no fsync in dpkg (the guest's disk is a throwaway snapshot).
rm -f /var/lib/man-db/auto-update
echo force-unsafe-io > /etc/dpkg/dpkg.cfg.d/wood3d-guest-unsafe-io

# --- install -------------------------------------------------------------------
t=$(up)
if apt-get install -y "$deb" < /dev/null > $out/install.log 2>&1; then
  ok "apt install ./$(basename "$deb") (offline) in $(echo "$t $(up)" | awk '{printf "%.1f", $2 - $1}') s"
else
  bad "apt install: $(tail -3 $out/install.log | tr '\n' ' ')"; finish
fi
say "user: $(id wood3d)"
check "user wood3d is in the groups video and gpio" sh -c 'id -nG wood3d | grep -qw video && id -nG wood3d | grep -qw gpio'
check "$state exists, owned by wood3d, mode 750" sh -c "[ \"\$(stat -c '%U %a' $state)\" = 'wood3d 750' ]"
check "udev rule installed (/lib/udev/rules.d/60-wood3d-gpio.rules)" test -f /lib/udev/rules.d/60-wood3d-gpio.rules
check "$conf is a conffile" sh -c "dpkg-query -W -f='\${Conffiles}' wood3d | grep -q $conf"
check "service enabled" sh -c '[ "$(systemctl is-enabled wood3dd)" = enabled ]'
check "service not started (the default config names no real hardware)" sh -c '! systemctl is-active --quiet wood3dd'

# --- start: READY, user, watchdog, stop ----------------------------------------
# The shipped unit says WatchdogSec=30; the test tightens it to 5 s (a drop-in) and waits 15 s:
# three watchdog periods in which the daemon's pings (every turn, ~200 ms apart) must come.
mkdir -p /run/systemd/system/wood3dd.service.d
printf '[Service]\nWatchdogSec=5\n' > /run/systemd/system/wood3dd.service.d/watchdog.conf
systemctl daemon-reload
t=$(up)
if systemctl start wood3dd; then
  ok "systemctl start wood3dd returned after READY=1 (Type=notify) in $(echo "$t $(up)" | awk '{printf "%.1f", $2 - $1}') s: $(systemctl show -p StatusText --value wood3dd)"
else
  bad "systemctl start wood3dd: $(systemctl status wood3dd --no-pager 2>&1 | tail -5 | tr '\n' ' ')"
fi
pid=$(systemctl show -p MainPID --value wood3dd)
say "running as user: $(ps -o user=,group=,supgrp= -p "$pid" 2>&1) (pid $pid)"
check "the daemon runs as wood3d, not root" sh -c "[ \"\$(ps -o user= -p $pid)\" = wood3d ]"
# The console as installed (/usr/share/wood3d/console, found beside the program): its page and three.js.
http_status() { bash -c 'exec 3<>/dev/tcp/127.0.0.1/8733 && printf "GET %s HTTP/1.0\r\nHost: localhost\r\n\r\n" "$1" >&3 && head -1 <&3 | cut -d" " -f2' _ "$1"; }
page=$(http_status /); three=$(http_status /vendor/three.module.js)
say "console: GET / -> $page, GET /vendor/three.module.js -> $three"
check "the installed console is served (/ and /vendor/three.module.js: 200)" sh -c "[ '$page' = 200 ] && [ '$three' = 200 ]"
say "watchdog: WatchdogUSec=$(systemctl show -p WatchdogUSec --value wood3dd) (the shipped unit: 30s); waiting 15 s"
sleep 15
check "watchdog holds: still active after 15 s with WatchdogSec=5, no restart, same pid" \
  sh -c "systemctl is-active --quiet wood3dd && [ \"\$(systemctl show -p NRestarts --value wood3dd)\" = 0 ] && [ \"\$(systemctl show -p MainPID --value wood3dd)\" = $pid ]"
t=$(up)
systemctl stop wood3dd
say "systemctl stop: $(echo "$t $(up)" | awk '{printf "%.1f", $2 - $1}') s, Result=$(systemctl show -p Result --value wood3dd), ExecMainStatus=$(systemctl show -p ExecMainStatus --value wood3dd)"
check "stop is clean (Result=success, exit status 0)" \
  sh -c '[ "$(systemctl show -p Result --value wood3dd)" = success ] && [ "$(systemctl show -p ExecMainStatus --value wood3dd)" = 0 ]'

# --- a session, from an edited conffile ----------------------------------------
# A short session: 3 presses of 320x256 sections, no pipeline (TCG renders and registers slowly).
sed -i 's/^open_at_launch = false/open_at_launch = true /; s/^presses = 40 /presses = 3  /; s/^width = 1280/width = 320/;
        s/^height = 1024/height = 256/; s/^enabled = true                 # process/enabled = false                # process/' $conf
echo "# edited by the guest test" >> $conf
t=$(up)
systemctl start wood3dd
i=0
while systemctl is-active --quiet wood3dd && [ $i -lt 600 ]; do sleep 0.2; i=$((i + 1)); done
say "session run: $(echo "$t $(up)" | awk '{printf "%.1f", $2 - $1}') s, Result=$(systemctl show -p Result --value wood3dd)"
session=$(ls -d $state/sessions/*/ 2>/dev/null | head -1)
n=$(ls "$session"sections/*.png 2>/dev/null | wc -l)
say "session stored: $session ($n sections, owner $(stat -c %U "$session" 2>/dev/null))"
check "a session of 3 sections stored under $state/sessions, owned by wood3d" \
  sh -c "[ $n -eq 3 ] && [ \"\$(stat -c %U $session)\" = wood3d ] && [ -s ${session}manifest.jsonl ]"
cp -r "$session" $out/session 2>/dev/null

# --- reinstall keeps the edited conffile ---------------------------------------
# dpkg itself (apt's solver adds nothing to a reinstall or a purge and costs TCG seconds).
t=$(up)
dpkg -i "$deb" < /dev/null > $out/reinstall.log 2>&1 || bad "reinstall: $(tail -3 $out/reinstall.log | tr '\n' ' ')"
say "reinstall (dpkg -i, the same version): $(echo "$t $(up)" | awk '{printf "%.1f", $2 - $1}') s"
check "reinstall kept the edited conffile" grep -q "edited by the guest test" $conf
say "conffile after reinstall: $(grep -c 'edited by the guest test' $conf) edited line, open_at_launch: $(grep '^open_at_launch' $conf | cut -c1-25)"

# --- the installed service on kernel devices, with the shipped libcamera bench config ---
# vimc (a libcamera camera) and gpio-sim (pedal line 0, microtome line 1): the
# service opens them as user wood3d through the groups video and gpio (the
# package's udev rule). The bench config changes only where vimc and gpio-sim
# are not a Pi: the chip and lines, vimc's frame size, no step-complete line,
# no pipeline, and the session opened at start.
tool=/root/in/gpio_sim_tool
if [ -x $tool ] && modprobe vimc && modprobe gpio-sim; then
  cfg=/sys/kernel/config/gpio-sim/w3d
  mkdir -p $cfg/bank0 && echo 4 > $cfg/bank0/num_lines && echo 1 > $cfg/live
  udevadm settle --timeout=30
  gpiosim=$(ls -d /sys/devices/platform/gpio-sim.*/gpiochip* 2>/dev/null | head -1)
  chip=$(basename "$gpiosim")
  say "devices: /dev/$chip ($(stat -c '%G %a' /dev/$chip 2>&1)), $(ls /dev/media* 2>&1 | tr '\n' ' ')(group $(stat -c %G /dev/media0 2>&1))"
  check "udev rule: /dev/$chip belongs to group gpio" sh -c "[ \"\$(stat -c %G /dev/$chip)\" = gpio ]"
  bench=/etc/wood3d/bench-vimc.toml
  sed -e "s/^chip = \"gpiochip0\"/chip = \"$chip\"/" -e 's/^pedal_line = 17 /pedal_line = 0  /' \
      -e 's/^microtome_line = 27 /microtome_line = 1  /' -e 's/^step_complete_line = 22 /step_complete_line = -1 /' \
      -e 's/^settle_ms = 600 /settle_ms = 50  /' -e 's/^width = 1280 /width = 636  /' -e 's/^height = 1024 /height = 480  /' \
      -e 's/^enabled = true                 # process/enabled = false                # process/' \
      -e 's/^open_at_launch = false/open_at_launch = true /' -e 's/^id = ""/id = "bench-vimc"/' \
      /usr/share/wood3d/bench-libcamera.toml > $bench
  echo pull-up > "$gpiosim/sim_gpio0/pull"
  printf '[Service]\nExecStart=\nExecStart=/usr/bin/wood3dd --config %s --data-dir %s\n' $bench $state \
    > /run/systemd/system/wood3dd.service.d/bench.conf
  systemctl daemon-reload
  t=$(up)
  systemctl start wood3dd || bad "start with $bench: $(journalctl -u wood3dd -n 5 --no-pager | tr '\n' ' ')"
  i=0
  until wood3d ctl status --data-dir $state 2>/dev/null | grep -q '"armed"'; do
    i=$((i + 1)); [ $i -gt 300 ] && break; sleep 0.2
  done
  say "bench config on vimc + $chip: armed after $(echo "$t $(up)" | awk '{printf "%.1f", $2 - $1}') s"
  $tool press "$gpiosim/sim_gpio0/pull" 3 1000 150 4 3 >> $out/commands.log 2>&1
  i=0
  until wood3d ctl status --data-dir $state 2>/dev/null | grep -Eq '"sections": ?3[^0-9]'; do
    i=$((i + 1)); [ $i -gt 150 ] && break; sleep 0.2
  done
  wood3d ctl status --data-dir $state > $out/bench-status.json 2>&1
  wood3d ctl finish --data-dir $state >> $out/commands.log 2>&1
  sleep 1
  systemctl stop wood3dd
  bs=$state/sessions/bench-vimc
  nb=$(ls $bs/sections/*.png 2>/dev/null | wc -l)
  say "bench session: $nb sections in $bs, $(grep -o '"camera": *"[^"]*"' $bs/sections/0000.json 2>/dev/null | head -1), owner $(stat -c %U $bs 2>&1)"
  check "the installed service ran 3 pedal presses on vimc + gpio-sim with the shipped libcamera config" \
    sh -c "[ $nb -eq 3 ] && [ \"\$(stat -c %U $bs)\" = wood3d ]"
  cp $bs/sections/0000.json $out/bench-0000.json 2>/dev/null
  rm -f /run/systemd/system/wood3dd.service.d/bench.conf && systemctl daemon-reload
else
  bad "vimc and gpio-sim for the bench config: no $tool or the modules did not load"
fi

# --- purge keeps the sessions ----------------------------------------------------
t=$(up)
dpkg --purge wood3d < /dev/null > $out/purge.log 2>&1 || bad "purge: $(tail -3 $out/purge.log | tr '\n' ' ')"
say "purge (dpkg --purge): $(echo "$t $(up)" | awk '{printf "%.1f", $2 - $1}') s"
say "after purge: $(ls $state 2>&1 | tr '\n' ' ')| sessions: $(ls $state/sessions 2>&1 | tr '\n' ' ')"
check "purge kept the session (its manifest and $n sections)" \
  sh -c "[ -s ${session}manifest.jsonl ] && [ \$(ls ${session}sections/*.png | wc -l) -eq $n ]"
check "purge removed the user, /etc/wood3d, the unit and the token" \
  sh -c "! getent passwd wood3d && [ ! -e /etc/wood3d ] && [ ! -e /lib/systemd/system/wood3dd.service ] && [ ! -e $state/token ]"
say "sessions now owned by $(stat -c %U:%G "$session" 2>&1)"
finish
