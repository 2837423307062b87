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
"$wood3dd" --config "$work/c.toml" --data-dir "$data" >"$work/log" 2>&1 &
pid=$!
for _ in $(seq 50); do [ -f "$data/control.json" ] && break; sleep 0.1; done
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
# Finish: the session is closed with its outputs; sessions lists it.
ctl finish | grep -q '"accepted": "finish"' || fail "finish"
for _ in $(seq 100); do ctl status | grep -q '"state": "idle"' && break; sleep 0.2; done
ctl sessions | python3 -c 'import json,sys; s=json.load(sys.stdin)["sessions"]; assert len(s)==1 and s[0]["finished"] and s[0]["sections"]==5, s' \
  || fail "sessions list"
[ -f "$data/sessions/$id/pipeline/volume.nrrd" ] || fail "finish wrote no volume"
kill -TERM "$pid"; wait "$pid"; rc=$?; pid=
[ "$rc" = 0 ] || fail "SIGTERM exit $rc"
out=$("$wood3d" ctl status --data-dir "$data" 2>&1) && fail "status with the daemon gone succeeded"
grep -q "is wood3dd running" <<<"$out" || fail "daemon-gone message: $out"
echo "control_api: all checks passed"
