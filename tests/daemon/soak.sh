#!/usr/bin/env bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# The soak: one long simulated session (virtual clock) with faults at random
# sections (camera timeouts, frozen and dropped frames, storage errors that
# pause the session) and wood3dd killed with SIGKILL about every KILL_EVERY
# sections, then restarted to resume, until the session finishes on its own.
# After each kill the session checks out (check_session.py) and no stored
# section is lost; at the end every cut is accounted (stored + missing +
# ignored presses = presses) and the daemon's memory (VmRSS) and open file
# descriptors, sampled every second, are reported per run, at the first
# sample 20 sections into the run and at its last; memory both whole and
# less the volume's slices the pipeline holds (one per section processed).
# Usage: soak.sh WOOD3DD CONFIG CHECKER [SECTIONS] [KILL_EVERY] [LONG_RUN]
#   LONG_RUN: sections of the last, uninterrupted run (default 2/5 of SECTIONS)
# Environment: WOOD3D_SOAK_SEED (1), WOOD3D_SOAK_OUT (a directory to keep
# samples.csv and the daemon's log in).
set -u
wood3dd=$1 config=$2 check=$3 sections=${4:-2000} every=${5:-300}
long=${6:-$((sections * 2 / 5))}
seed=${WOOD3D_SOAK_SEED:-1}
work=$(mktemp -d)
out=${WOOD3D_SOAK_OUT:-$work}
mkdir -p "$out"
pid=
trap '[ -n "$pid" ] && kill -9 "$pid" 2>/dev/null; rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; [ -f "$out/daemon.log" ] && tail -20 "$out/daemon.log"; exit 1; }
t_start=$SECONDS

# Faults at random sections (seeded): 1 % each of camera timeouts, frozen and
# dropped frames, 0.5 % storage errors; kill points every ~KILL_EVERY.
read -r faults kills < <(python3 - "$sections" "$every" "$long" "$seed" <<'PY'
import random, sys
n, every, long, seed = (int(a) for a in sys.argv[1:])
rng = random.Random(seed)
pick = lambda share: sorted(rng.sample(range(1, n), max(1, int(n * share))))
f = {"camera_timeout_sections": pick(0.01), "frozen_sections": pick(0.01),
     "dropped_sections": pick(0.01), "storage_error_sections": pick(0.005)}
kills, at = [], 0
while True:
    at += every + rng.randint(-every // 4, every // 4)
    if at > n - long: break
    kills.append(at)
print(";".join("%s=%s" % (k, v) for k, v in f.items()).replace(" ", ""), ",".join(map(str, kills)))
PY
)
cp "$config" "$work/soak.toml"
sed -i "s/^presses = .*/presses = $sections/; s/^id = .*/id = \"soak\"/; s/^port = .*/port = 0/" "$work/soak.toml"
IFS=';' read -ra lists <<<"$faults"
for kv in "${lists[@]}"; do sed -i "s/^${kv%%=*} = .*/${kv%%=*} = ${kv#*=}/" "$work/soak.toml"; done
grep -q "^frozen_sections = \[[0-9]" "$work/soak.toml" || fail "faults not written into the config"
s="$work/data/sessions/soak"
cuts() { [ -f "$s/manifest.jsonl" ] && grep -c '"kind":"cut"' "$s/manifest.jsonl" || echo 0; }
echo "run,seconds,cuts,processed,rss_kb,fds" >"$out/samples.csv"

# One run of the daemon: samples every second (cuts in the manifest, the
# pipeline's processed count from /v1/status, VmRSS, open fds) until it
# exits or, when `until` is given, until the session has that many cuts
# (then SIGKILL).
run() {
  local n=$1 until=${2:-} url= token=
  rm -f "$work/data/control.json"
  "$wood3dd" --config "$work/soak.toml" --data-dir "$work/data" >>"$out/daemon.log" 2>&1 &
  pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    local c rss fds done_=
    c=$(cuts)
    if [ -z "$url" ] && [ -f "$work/data/control.json" ]; then
      url=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["url"])' "$work/data/control.json")
      token=$(cat "$work/data/token")
    fi
    [ -n "$url" ] && done_=$(curl -s -m 2 -H "Authorization: Bearer $token" "$url/v1/status" | grep -o '"processed": [0-9]*' | grep -o '[0-9]*')
    rss=$(awk '/^VmRSS/ {print $2}' "/proc/$pid/status" 2>/dev/null)
    fds=$(ls "/proc/$pid/fd" 2>/dev/null | wc -l)
    [ -n "$rss" ] && [ -n "$done_" ] && echo "$n,$SECONDS,$c,$done_,$rss,$fds" >>"$out/samples.csv"
    if [ -n "$until" ] && [ "$c" -ge "$until" ]; then
      sleep "0.$((RANDOM % 10))"
      kill -9 "$pid" 2>/dev/null
      break
    fi
    sleep 1
  done
  wait "$pid"; local rc=$?
  pid=
  return $rc
}

RANDOM=$seed
stored_before="[]"
n=0
IFS=',' read -ra points <<<"$kills"
for at in "${points[@]}"; do
  n=$((n + 1))
  run "$n" "$at"
  python3 "$check" "$s" >"$work/now.json" 2>"$work/why" || { cat "$work/why"; fail "after kill $n: session inconsistent"; }
  python3 - "$stored_before" "$work/now.json" <<'PY' || fail "after kill $n: a stored section was lost"
import json, sys
lost = set(json.loads(sys.argv[1])) - set(json.load(open(sys.argv[2]))["sections"])
assert not lost, "lost sections %s" % sorted(lost)
PY
  stored_before=$(python3 -c 'import json,sys; print(json.dumps(json.load(open(sys.argv[1]))["sections"]))' "$work/now.json")
  echo "soak: kill $n at $(cuts) cuts, $(($SECONDS - t_start)) s"
done
n=$((n + 1))
run "$n" || fail "the last run exited with an error"
python3 "$check" "$s" --finished >"$work/final.json" || fail "final session check"
python3 - "$work/final.json" "$s/manifest.jsonl" "$sections" "$out/samples.csv" "${#points[@]}" "$((SECONDS - t_start))" "$stored_before" "$s/pipeline/volume.nrrd" <<'PY' || fail "accounting or resources"
import csv, json, sys
r = json.load(open(sys.argv[1])); presses = int(sys.argv[3])
fin = [json.loads(l) for l in open(sys.argv[2]) if "\"kind\":\"finished\"" in l][-1]["summary"]
stored, missing = set(r["sections"]), [m["index"] for m in r["missing"]]
assert set(json.loads(sys.argv[7])) <= stored, "a stored section was lost"
assert sorted(list(stored) + missing) == list(range(len(stored) + len(missing))), "indices not continuous"
assert fin["sections"] == len(stored) and fin["missing"] == len(missing), (fin, len(stored), len(missing))
total = fin["sections"] + fin["missing"] + fin["ignored_presses"]
assert total == presses, "stored %d + missing %d + ignored %d = %d, not the %d presses" % (
    fin["sections"], fin["missing"], fin["ignored_presses"], total, presses)
w, h = (int(v) for v in [l for l in open(sys.argv[8], "rb").read(2048).decode("latin-1").splitlines() if l.startswith("sizes:")][0].split()[1:3])
slice_kb = w * h / 1024  # the in-memory volume grows by one slice per section processed
rows = [dict(run=int(a["run"]), cuts=int(a["cuts"]), done=int(a["processed"]), rss=int(a["rss_kb"]), fds=int(a["fds"]))
        for a in csv.DictReader(open(sys.argv[4]))]
print("soak: %d presses: %d stored + %d missing + %d ignored; %d kills; %d s" % (
    presses, fin["sections"], fin["missing"], fin["ignored_presses"], int(sys.argv[5]), int(sys.argv[6])))
reasons = {}
for m in r["missing"]:
    key = m["reason"][:48]
    reasons[key] = reasons.get(key, 0) + 1
print("soak: missing by reason: %s" % reasons)
print("soak: volume slice %dx%d = %.0f KiB; 'other' = RSS less the slices the pipeline holds" % (w, h, slice_kb))
depth = int([l for l in open(sys.argv[8], "rb").read(2048).decode("latin-1").splitlines() if l.startswith("sizes:")][0].split()[3])
for run in sorted({x["run"] for x in rows}):
    rs = [x for x in rows if x["run"] == run]
    first = next((x for x in rs if x["cuts"] >= rs[0]["cuts"] + 20), rs[0]); last = dict(rs[-1])
    # /v1/status is published per turn: while the last run's pipeline drains
    # at finish its count is stale, and at the end the volume is whole.
    if run == rows[-1]["run"]:
        last["done"] = depth
    other = lambda x: (x["rss"] - x["done"] * slice_kb) / 1024
    print("soak: run %d: cuts %d..%d, processed %d..%d; RSS %d -> %d MiB (max %d), other %.0f -> %.0f MiB; fds %d -> %d (max %d)" % (
        run, rs[0]["cuts"], last["cuts"], first["done"], last["done"], first["rss"] // 1024, last["rss"] // 1024,
        max(x["rss"] for x in rs) // 1024, other(first), other(last), first["fds"], last["fds"], max(x["fds"] for x in rs)))
    # Flat: within the run, from 20 sections in to the end.
    assert last["fds"] <= first["fds"] + 4, "run %d: file descriptors grew %d -> %d" % (run, first["fds"], last["fds"])
    assert other(last) <= other(first) * 1.1 + 32, "run %d: memory beside the volume grew %.0f -> %.0f MiB" % (
        run, other(first), other(last))
PY
echo "soak: all checks passed"
