#!/usr/bin/env bash
# wood3dd's control API through `wood3d ctl` and raw HTTP: the token file's
# mode, start / status / stop / finish / sessions, file fetches, and clear
# 4xx JSON errors for a wrong token, bad requests and commands out of turn.
# Usage: control_api.sh WOOD3DD WOOD3D CONFIG
set -u
wood3dd=$1 wood3d=$2 config=$3
work=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill -9 "$pid" 2>/dev/null; rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; [ -f "$work/log" ] && tail -20 "$work/log"; exit 1; }
cp "$config" "$work/c.toml"
sed -i 's/^open_at_launch = .*/open_at_launch = false/; s/^exit_when_done = .*/exit_when_done = false/; s/^port = .*/port = 0/; s/^presses = .*/presses = 5/' "$work/c.toml"
data="$work/data"
# wood3dd on c.toml in the background ($pid), once its control.json is there.
start_daemon() {
  rm -f "$data/control.json"
  "$wood3dd" --config "$work/c.toml" --data-dir "$data" >"$work/log" 2>&1 &
  pid=$!
  for _ in $(seq 50); do [ -f "$data/control.json" ] && break; sleep 0.1; done
}
start_daemon
[ -f "$data/control.json" ] || fail "no control.json"
[ "$(stat -c %a "$data/token")" = 600 ] || fail "token file mode $(stat -c %a "$data/token")"
ctl() { "$wood3d" ctl "$1" --data-dir "$data" "${@:2}"; }
url=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["url"])' "$data/control.json")
token=$(cat "$data/token")

ctl status | grep -q '"state": "idle"' || fail "idle status"
out=$("$wood3d" ctl stop --data-dir "$data" 2>&1) && fail "stop without a session accepted"
grep -q "409.*no session is active" <<<"$out" || fail "stop message: $out"
ctl start --species walnut --specimen "J. regia 7" --notes "API test" | grep -q '"accepted": "start"' || fail "start"
for _ in $(seq 100); do ctl status | grep -q '"sections": 5' && break; sleep 0.2; done
st=$(ctl status)
grep -q '"sections": 5' <<<"$st" || fail "five sections: $st"
grep -q '"state": "armed"' <<<"$st" || fail "armed: $st"
out=$("$wood3d" ctl start --data-dir "$data" 2>&1) && fail "second start accepted"
grep -q "409.*a session is active" <<<"$out" || fail "second start message: $out"
id=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["session"])' "$st")
# Files: a section, its sidecar (the start's info is in the manifest), the latest preview.
curl -sf -H "Authorization: Bearer $token" "$url/v1/sessions/$id/files/sections/0002.png" -o "$work/s.png" || fail "fetch a section"
cmp -s "$work/s.png" "$data/sessions/$id/sections/0002.png" || fail "fetched section differs"
curl -sf -H "Authorization: Bearer $token" "$url/v1/sessions/$id/files/manifest.jsonl" | head -1 | grep -q '"species":"walnut".*"specimen":"J. regia 7"' \
  || fail "the start's info is not in the manifest"
for _ in $(seq 50); do
  curl -sf -H "Authorization: Bearer $token" "$url/v1/preview/latest.png" -o "$work/p.png" && break; sleep 0.2
done
head -c 8 "$work/p.png" | od -An -c | grep -q "P   N   G" || fail "latest preview is not a PNG"
# Errors: wrong token, path escape, unknown endpoint, bad body.
code=$(curl -s -o "$work/e.json" -w '%{http_code}' -H "Authorization: Bearer nope" "$url/v1/status")
[ "$code" = 401 ] && grep -q '"error"' "$work/e.json" || fail "wrong token: $code $(cat "$work/e.json")"
code=$(curl -s -o "$work/e.json" -w '%{http_code}' -H "Authorization: Bearer $token" "$url/v1/sessions/$id/files/..%2F..%2Ftoken")
[ "$code" = 400 ] || [ "$code" = 404 ] || fail "path escape: $code"
grep -q "$token" "$work/e.json" && fail "the token leaked through a file fetch"
code=$(curl -s -o "$work/e.json" -w '%{http_code}' -H "Authorization: Bearer $token" "$url/v1/nothing")
[ "$code" = 404 ] && grep -q '"error"' "$work/e.json" || fail "unknown endpoint: $code"
code=$(curl -s -o "$work/e.json" -w '%{http_code}' -X POST -H "Authorization: Bearer $token" -d '{"colour":"red"}' "$url/v1/sessions")
[ "$code" = 400 ] && grep -q "unknown field 'colour'" "$work/e.json" || fail "bad body: $code $(cat "$work/e.json")"
code=$(curl -s -o "$work/e.json" -w '%{http_code}' -X POST -H "Authorization: Bearer $token" -d 'not json' "$url/v1/sessions")
[ "$code" = 400 ] || fail "not JSON: $code"
# A request that is not valid UTF-8, with a broken Range, before the token check: refused, not a crash.
curl -s -o /dev/null -H "Range: bytes=abc" "$url/%FF%FE" || true
curl -s -o /dev/null -H "Range: bytes=abc" -H "Authorization: Bearer $token" "$url/v1/sessions/$id/files/%FF" || true
kill -0 "$pid" 2>/dev/null || fail "the daemon died on a malformed request"
ctl status >/dev/null || fail "status after a malformed request"
# Exposure: only regular files inside the session are served. Symlinks out of
# it (a file, a session id), devices, directories and FIFOs are refused at once.
sess="$data/sessions/$id"
ln -s /etc/passwd "$sess/x"
ln -s / "$data/sessions/evil"
ln -s /dev/zero "$sess/zero"
mkfifo "$sess/fifo"
get() { curl -s -m 5 -o "$work/e.json" -w '%{http_code}' -H "Authorization: Bearer $token" "$url/v1/sessions/$1"; }
for path in "$id/files/x" "evil/files/etc/passwd" "$id/files/zero" "$id/files/sections" "$id/files/fifo"; do
  code=$(get "$path")
  [ "$code" = 403 ] || [ "$code" = 404 ] || fail "$path: served with $code"
  grep -q "root:" "$work/e.json" && fail "$path: the password file leaked"
  grep -q '"error"' "$work/e.json" || fail "$path: no JSON error: $(cat "$work/e.json")"
done
code=$(get "$id/files/fifo"); [ "$code" = 403 ] && grep -q "not served" "$work/e.json" || fail "fifo: $code $(cat "$work/e.json")"
fifo_pids=()
for _ in $(seq 12); do get "$id/files/fifo" >/dev/null & fifo_pids+=($!); done
wait "${fifo_pids[@]}"
t0=$(date +%s%N); ctl status >/dev/null || fail "status after FIFO requests"
[ $(( ($(date +%s%N) - t0) / 1000000 )) -lt 3000 ] || fail "status slow after FIFO requests"
rm -f "$sess/x" "$sess/zero" "$sess/fifo" "$data/sessions/evil"
# Large files are streamed: a 300 MB file does not grow the daemon by its size.
truncate -s 300M "$sess/big.bin"
hwm() { awk '/VmHWM/ {print $2}' "/proc/$pid/status"; }
before=$(hwm)
curl -sf -H "Authorization: Bearer $token" "$url/v1/sessions/$id/files/big.bin" -o "$work/big.bin" || fail "fetch big.bin"
[ "$(stat -c %s "$work/big.bin")" = 314572800 ] || fail "big.bin: $(stat -c %s "$work/big.bin") bytes"
grew=$(( $(hwm) - before ))
[ "$grew" -lt 65536 ] || fail "fetching 300 MB grew the daemon's peak by $grew kB"
rm -f "$sess/big.bin" "$work/big.bin"
# A body beyond the limit is refused without being buffered.
head -c 1048576 /dev/zero | tr '\0' x >"$work/big.json"
code=$(curl -s -o "$work/e.json" -w '%{http_code}' -X POST -H "Authorization: Bearer $token" --data-binary @"$work/big.json" "$url/v1/sessions")
[ "$code" = 413 ] || fail "1 MB body: $code $(cat "$work/e.json")"
# Slow clients (a header line every 3 s) are dropped and do not starve the workers.
hostport=${url#http://}
python3 - "${hostport%:*}" "${hostport##*:}" <<'PY' &
import socket, sys, time
socks = []
for _ in range(40):
    s = socket.create_connection((sys.argv[1], int(sys.argv[2])))
    s.sendall(b"GET /v1/status HTTP/1.1\r\n")
    socks.append(s)
for i in range(3):
    time.sleep(3)
    for s in socks:
        try: s.sendall(b"X-Slow-%d: 1\r\n" % i)
        except OSError: pass
PY
slow=$!
sleep 1
for _ in 1 2 3; do
  t0=$(date +%s%N)
  curl -sf -m 10 -H "Authorization: Bearer $token" "$url/v1/status" >/dev/null || fail "status with slow clients connected"
  ms=$(( ($(date +%s%N) - t0) / 1000000 ))
  [ "$ms" -lt 5000 ] || fail "status took $ms ms with slow clients connected"
  sleep 2
done
wait "$slow"
# Finish: the session is closed with its outputs; sessions lists it.
ctl finish | grep -q '"accepted": "finish"' || fail "finish"
for _ in $(seq 100); do ctl status | grep -q '"state": "idle"' && break; sleep 0.2; done
ctl sessions | python3 -c 'import json,sys; s=json.load(sys.stdin)["sessions"]; assert len(s)==1 and s[0]["finished"] and s[0]["sections"]==5, s' \
  || fail "sessions list"
[ -f "$data/sessions/$id/pipeline/volume.nrrd" ] || fail "finish wrote no volume"
# start, stop, finish in quick succession: a finish answered 202 is carried
# out (the session ends finished), never lost.
for delay in 0.05 0.1 0.2; do
  ctl start >/dev/null || fail "start (race $delay)"
  sleep "$delay"; ctl stop >/dev/null 2>&1
  sleep "$delay"
  if out=$(ctl finish 2>&1); then
    for _ in $(seq 100); do ctl status | grep -q '"state": "idle"' && ! ctl status | grep -q open_session && break; sleep 0.2; done
    ctl sessions | python3 -c 'import json,sys; s=json.load(sys.stdin)["sessions"]; assert all(x["finished"] for x in s), s' \
      || fail "finish answered 202 after a stop ($delay s) but the session stayed open: $out"
  else
    grep -q "409" <<<"$out" || fail "finish after a stop: $out"
    # Refused: the stopped session is open; resume it and finish it.
    ctl start >/dev/null || fail "resume (race $delay)"
    for _ in $(seq 50); do ctl finish >/dev/null 2>&1 && break; sleep 0.1; done
    for _ in $(seq 100); do ctl status | grep -q '"state": "idle"' && ! ctl status | grep -q open_session && break; sleep 0.2; done
  fi
done
kill -TERM "$pid"; wait "$pid"; rc=$?; pid=
[ "$rc" = 0 ] || fail "SIGTERM exit $rc"
out=$("$wood3d" ctl status --data-dir "$data" 2>&1) && fail "status with the daemon gone succeeded"
grep -q "is wood3dd running" <<<"$out" || fail "daemon-gone message: $out"
# A token file others can read is refused, naming the file and its mode.
chmod 644 "$data/token"
out=$("$wood3dd" --config "$work/c.toml" --data-dir "$data" 2>&1) && fail "a 0644 token file was used"
grep -q "token file $data/token: mode 0644 lets group or others read it" <<<"$out" || fail "token mode message: $out"
chmod 600 "$data/token"
# IPv6: the URL has brackets and ctl reaches it; beyond loopback over TLS (tests/daemon/control_tls.sh).
sed -i 's/^listen = .*/listen = "::1"/' "$work/c.toml"
start_daemon
grep -q '"url": "http://\[::1\]:[0-9]*"' "$data/control.json" || fail "IPv6 URL: $(cat "$data/control.json")"
ctl status | grep -q '"state": "idle"' || fail "ctl over IPv6"
grep -qi "warn" "$work/log" && fail "a warning for loopback: $(cat "$work/log")"
kill -TERM "$pid"; wait "$pid"; pid=
sed -i 's/^listen = .*/listen = "::"/' "$work/c.toml"
start_daemon
grep -q '"url": "https://\[::\]:[0-9]*"' "$data/control.json" || fail "IPv6 any URL (TLS beyond loopback): $(cat "$data/control.json")"
ctl status | grep -q '"state": "idle"' || fail "ctl to ::"
kill -TERM "$pid"; wait "$pid"; pid=
# A finish while paused on storage (section 2's PNG write fails three times,
# one retry a second, at bench pace with a press every 2 s) is a finish, never a stop. Taken at the
# retry after the third failure, the session finishes with the paused cut
# listed missing; taken earlier, the finish's own write meets the last
# failure and the session stays open with a message, to be finished later.
# Either way the finished line adds up: sections + missing = cuts.
finish_while_paused() {  # DELAY EXPECT(finished|open)
  local pdata="$work/pause$1" purl ptoken
  cp "$work/c.toml" "$work/p.toml"
  sed -i 's/^listen = .*/listen = "127.0.0.1"/; s/^clock = .*/clock = "real"/; s/^interval_ms = .*/interval_ms = 2000/; s/^presses = .*/presses = 6/; s/^storage_error_sections = .*/storage_error_sections = [2]/; s/^open_at_launch = .*/open_at_launch = true/' "$work/p.toml"
  "$wood3dd" --config "$work/p.toml" --data-dir "$pdata" >"$work/log" 2>&1 &
  pid=$!
  pctl() { "$wood3d" ctl "$1" --data-dir "$pdata" "${@:2}"; }
  for _ in $(seq 600); do [ -f "$pdata/control.json" ] && break; sleep 0.05; done
  purl=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["url"])' "$pdata/control.json")
  ptoken=$(cat "$pdata/token")
  # The pause begins when the first failure is logged; the retries follow
  # one and two seconds later (a sleep each, whatever the load).
  local until=$((SECONDS + 60))
  while [ $SECONDS -lt $until ] && ! grep -q "paused until it can be" "$work/log"; do sleep 0.01; done
  grep -q "paused until it can be" "$work/log" || fail "never paused on storage: $(cat "$work/log")"
  sleep "$1"
  curl -sf -X POST -d "" -H "Authorization: Bearer $ptoken" "$purl/v1/session/finish" | grep -q '"accepted": "finish"' \
    || fail "finish while paused refused"
  for _ in $(seq 100); do pctl status | grep -q '"state": "idle"' && break; sleep 0.1; done
  grep -q "stopped on request" "$work/log" && fail "a finish while paused became a stop: $(cat "$work/log")"
  if [ "$2" = open ]; then
    grep -q "cannot be finished (.*Input/output error (injected)); it stays open" "$work/log" || fail "finish meeting the failure: $(cat "$work/log")"
    pctl start >/dev/null || fail "resume after the refused finish"
    for _ in $(seq 50); do pctl finish >/dev/null 2>&1 && break; sleep 0.1; done
    for _ in $(seq 100); do pctl status | grep -q '"state": "idle"' && ! pctl status | grep -q open_session && break; sleep 0.2; done
  fi
  python3 - "$pdata"/sessions/*/manifest.jsonl "$2" <<'PY' || fail "finish while paused ($1 s): $(cat "$work/log")"
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
cuts = [l["index"] for l in lines if l["kind"] == "cut"]
missing = {l["index"]: l["reason"] for l in lines if l["kind"] == "missing"}
fin = [l for l in lines if l["kind"] == "finished"]
assert len(fin) == 1, "not finished once: %d finished lines" % len(fin)
s = fin[0]["summary"]
assert s["sections"] + s["missing"] == len(cuts), (s, len(cuts))
assert s["missing"] == len(missing), (s, missing)
assert 2 in missing, missing
if sys.argv[2] == "finished":
    assert len(cuts) == 3 and "finished before the section was stored" in missing[2], (cuts, missing)
else:
    assert "cut, not imaged" in missing[2], missing
print("control_api: finish while paused (%s): %d sections + %d missing = %d cuts, %d presses ignored" % (
    sys.argv[2], s["sections"], s["missing"], len(cuts), s["ignored_presses"]))
PY
  kill -TERM "$pid"; wait "$pid"; pid=
}
finish_while_paused 1.4 finished
finish_while_paused 0.3 open
echo "control_api: all checks passed"
