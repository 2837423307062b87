#!/usr/bin/env bash
# The daemon's cycle timings with a viewer streaming the viewfinder and
# without, side by side (run by hand, not a test): wood3dd on the simulated
# station with a real clock plays PRESSES scripted presses 1.5 s apart, four
# runs alternating (without, with, without, with) so that the machine's
# drift falls on both. With: curl reads GET /v1/preview/stream.mjpg for the
# whole run. From each section's sidecar (times_ms, station clock): press to
# step pulse (the press's wait for the cycle: debounce, and a preview
# exposure in flight), step pulse to exposure start (the step and settle),
# and per run the sections stored. Prints one line per run and the medians.
# Usage: bench/viewfinder_cycles.sh WOOD3DD CONFIG [PRESSES]
set -u
wood3dd=$1 config=$2 presses=${3:-12}
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null; rm -rf "$work"' EXIT
run() {  # MODE N
  local dir=$work/$1-$2 viewer=
  mkdir -p "$dir"
  sed "s/^clock = .*/clock = \"real\"/; s/^port = .*/port = 0/; s/^presses = .*/presses = $presses/; s/^live_mesh = .*/live_mesh = false/" \
    "$config" >"$dir/c.toml"
  "$wood3dd" --config "$dir/c.toml" --data-dir "$dir/data" >"$dir/log" 2>&1 &
  local pid=$!
  for _ in $(seq 100); do [ -f "$dir/data/control.json" ] && break; sleep 0.05; done
  if [ "$1" = stream ]; then
    local url
    url=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["url"])' "$dir/data/control.json")
    curl -sN -H "Authorization: Bearer $(cat "$dir/data/token")" "$url/v1/preview/stream.mjpg" -o "$dir/stream" &
    viewer=$!
  fi
  wait "$pid"
  if [ -n "$viewer" ]; then kill "$viewer" 2>/dev/null; wait "$viewer" 2>/dev/null; fi
  python3 - "$1" "$dir" <<'PY'
import glob, json, statistics, sys
mode, d = sys.argv[1], sys.argv[2]
rows = [json.load(open(f))["times_ms"] for f in sorted(glob.glob(d + "/data/sessions/*/sections/*.json"))]
wait = [r["step_pulse"] - r["press"] for r in rows]
step = [r["exposure_start"] - r["step_pulse"] for r in rows]
frames = 0
try:
    frames = open(d + "/stream", "rb").read().count(b"Content-Type: image/jpeg")
except OSError:
    pass
print(json.dumps({"mode": mode, "sections": len(rows), "press_to_step_ms": [round(statistics.median(wait), 1), round(max(wait), 1)],
                  "step_to_exposure_ms": [round(statistics.median(step), 1), round(max(step), 1)], "viewer_frames": frames}))
PY
}
for i in 1 2; do run plain "$i"; run stream "$i"; done | tee "$work/runs"
python3 - "$work/runs" <<'PY'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
for mode in ("plain", "stream"):
    r = [x for x in runs if x["mode"] == mode]
    print(f"{mode}: press to step median {statistics.median(x['press_to_step_ms'][0] for x in r):.1f} ms, "
          f"step to exposure median {statistics.median(x['step_to_exposure_ms'][0] for x in r):.1f} ms, "
          f"sections {[x['sections'] for x in r]}")
PY
