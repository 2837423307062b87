# SPDX-License-Identifier: AGPL-3.0-or-later
"""wood3dd under systemd's eyes, without systemd: the unit file verified by
systemd-analyze, then the daemon run with NOTIFY_SOCKET pointing at a socket
of ours, as systemd would for Type=notify, and its messages checked:
READY=1 once the session is open (before the first section), WATCHDOG=1
throughout at less than half of WatchdogSec apart, STATUS= with the state,
STOPPING=1 at the end.
Usage: systemd_notify.py WOOD3DD CONFIG UNIT_FILE
"""
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time

wood3dd, config, unit = sys.argv[1:4]
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


work = tempfile.mkdtemp()
try:
    # 1. The unit as installed, with ExecStart at the binary under test.
    text = open(unit).read()
    watchdog_s = float(re.search(r"^WatchdogSec=(\d+)", text, re.M).group(1))
    check("Type=notify" in text, "unit: Type=notify")
    local = os.path.join(work, "wood3dd.service")
    with open(local, "w") as f:
        f.write(re.sub(r"^ExecStart=\S+", "ExecStart=" + os.path.abspath(wood3dd), text, flags=re.M))
    if shutil.which("systemd-analyze"):
        v = subprocess.run(["systemd-analyze", "verify", local], capture_output=True, text=True)
        problems = [l for l in (v.stdout + v.stderr).splitlines() if "wood3dd.service" in l]
        check(v.returncode == 0 and not problems, f"systemd-analyze verify: rc {v.returncode} {problems}")
    else:
        print("skip  systemd-analyze not installed: unit syntax not verified")

    # 2. The notify protocol.
    path = os.path.join(work, "notify.sock")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    sock.settimeout(0.2)
    env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC=str(int(watchdog_s * 1e6)))
    data = os.path.join(work, "data")
    proc = subprocess.Popen([wood3dd, "--config", config, "--data-dir", data], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    messages = []  # (time, text)
    deadline = time.time() + 600
    while time.time() < deadline:
        try:
            messages.append((time.time(), sock.recv(4096).decode()))
        except socket.timeout:
            if proc.poll() is not None:
                break
    out = proc.communicate()[0]
    check(proc.returncode == 0, f"wood3dd exit code {proc.returncode}")
    fields = [(t, line) for t, m in messages for line in m.split("\n") if line]
    ready = [t for t, l in fields if l == "READY=1"]
    watchdog = [t for t, l in fields if l == "WATCHDOG=1"]
    status = [l for t, l in fields if l.startswith("STATUS=")]
    stopping = [t for t, l in fields if l == "STOPPING=1"]
    check(len(ready) == 1, f"READY=1 sent once ({len(ready)})")
    check(len(watchdog) >= 10, f"WATCHDOG=1 sent {len(watchdog)} times")
    if watchdog and ready:
        beats = [ready[0]] + watchdog + (stopping[:1] or [])
        gap = max(b - a for a, b in zip(beats, beats[1:]))
        check(gap < watchdog_s / 2, f"longest watchdog gap {gap:.2f} s (WatchdogSec={watchdog_s:.0f})")
    check(any(s.startswith("STATUS=armed") for s in status), f"STATUS=armed seen ({len(status)} STATUS lines)")
    counts = [int(m.group(1)) for s in status for m in [re.search(r": (\d+) sections, \d+ missing", s)] if m]
    check(counts == list(range(0, 41)), f"STATUS after each section: {counts[:3]} ... {counts[-3:]} (0 ... 40 expected)")
    check(len(stopping) == 1 and stopping[0] >= max(t for t, _ in fields if _ != "STOPPING=1"),
          "STOPPING=1 sent last")
    stored = out.count("sections stored")
    check(stored >= 1, "the session finished: " + (out.strip().splitlines()[-2] if out.strip() else "no output"))
finally:
    shutil.rmtree(work, ignore_errors=True)

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("systemd_notify: all passed")
