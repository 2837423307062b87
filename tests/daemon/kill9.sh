#!/usr/bin/env bash
# wood3dd killed with SIGKILL at random moments across one session, and
# restarted each time: no stored section is ever lost or corrupted, the
# numbering stays continuous, and every section cut is in the end either
# stored or recorded missing with a reason; every mask in pipeline/ has its
# coverage beside it. Then SIGTERM: the current cycle finishes and the
# session stays open to resume.
# Usage: kill9.sh WOOD3DD CONFIG CHECKER [KILLS]
set -u
wood3dd=$1 config=$2 check=$3 kills=${4:-20}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
presses=120  # more than 20 short runs can cut: the session is still open when the kills end
cp "$config" "$work/k.toml"
sed -i "s/^presses = .*/presses = $presses/; s/^id = .*/id = \"kill9\"/; s/^port = .*/port = 0/" "$work/k.toml"
s="$work/data/sessions/kill9"
RANDOM=${WOOD3D_KILL_SEED:-7}
stored_before="[]"
killed=0
i=0
while [ "$killed" -lt "$kills" ] && [ "$i" -lt $((3 * kills)) ]; do
  i=$((i + 1))
  "$wood3dd" --config "$work/k.toml" --data-dir "$work/data" >>"$work/log" 2>&1 &
  pid=$!
  # 0.2 .. 1.7 s: from start-up (resume, re-feeding the pipeline) to mid-cycle.
  sleep "$(printf '0.%03d' $((RANDOM % 1000)))"
  sleep "0.$((2 + RANDOM % 7))"
  if kill -9 "$pid" 2>/dev/null; then killed=$((killed + 1)); fi
  wait "$pid" 2>/dev/null
  [ -f "$s/manifest.jsonl" ] || continue
  python3 "$check" "$s" >"$work/now.json" 2>"$work/why" || { cat "$work/why"; fail "after kill $i: session inconsistent"; }
  python3 - "$stored_before" "$work/now.json" <<'PY' || fail "after kill $i: a stored section was lost"
import json, sys
before = set(json.loads(sys.argv[1])); now = set(json.load(open(sys.argv[2]))["sections"])
lost = before - now
assert not lost, "lost sections %s" % sorted(lost)
PY
  python3 - "$s/pipeline" <<'PY' || fail "after kill $i: a mask without its coverage"
import os, sys
def names(d):
    d = os.path.join(sys.argv[1], d)
    return {f for f in os.listdir(d) if not f.startswith(".")} if os.path.isdir(d) else set()
alone = names("masks") - names("coverage")
assert not alone, "masks without coverage: %s" % sorted(alone)
PY
  stored_before=$(python3 -c 'import json,sys; print(json.dumps(json.load(open(sys.argv[1]))["sections"]))' "$work/now.json")
done
[ "$killed" -ge "$kills" ] || fail "only $killed of $kills kills hit a running daemon"

# SIGTERM mid-session: the cycle under way finishes, the session stays open.
# At bench pace (real clock), so that the session cannot end before the signal.
sed 's/^clock = .*/clock = "real"/' "$work/k.toml" >"$work/real.toml"
"$wood3dd" --config "$work/real.toml" --data-dir "$work/data" >"$work/term.log" 2>&1 &
pid=$!
# Once it has resumed the session (its signal guard is in place by then; a
# loaded machine can take seconds to get there), a little into the cycle.
for _ in $(seq 300); do grep -q "resumed" "$work/term.log" && break; sleep 0.1; done
sleep 0.5
kill -TERM "$pid"
wait "$pid"; rc=$?
[ "$rc" = 0 ] || { cat "$work/term.log"; fail "SIGTERM: exit code $rc"; }
grep -q "stopped by signal; session .* stays open" "$work/term.log" || { cat "$work/term.log"; fail "SIGTERM message"; }
python3 "$check" "$s" >/dev/null || fail "after SIGTERM: session inconsistent"

# And to the end.
"$wood3dd" --config "$work/k.toml" --data-dir "$work/data" >"$work/last.log" 2>&1 || { cat "$work/last.log"; fail "final run"; }
python3 "$check" "$s" --finished >"$work/final.json" || fail "final session check"
python3 - "$stored_before" "$work/final.json" "$presses" "$killed" <<'PY' || fail "final accounting"
import json, sys
before = set(json.loads(sys.argv[1])); r = json.load(open(sys.argv[2])); presses = int(sys.argv[3])
now = set(r["sections"]); missing = [m["index"] for m in r["missing"]]
assert before <= now, "lost %s" % sorted(before - now)
assert sorted(list(now) + missing) == list(range(presses)), (sorted(now), missing)
assert all("cut, not imaged" in m["reason"] for m in r["missing"]), r["missing"]
print("kill9: %d kills; %d sections stored, %d cut but not imaged (the daemon died mid-cycle), all accounted for"
      % (int(sys.argv[4]), len(now), len(missing)))
PY
python3 - "$s/pipeline" "$work/final.json" <<'PY' || fail "final: masks and coverage"
import json, os, sys
p = sys.argv[1]; stored = len(json.load(open(sys.argv[2]))["sections"])
def names(d): return sorted(f for f in os.listdir(os.path.join(p, d)) if not f.startswith("."))
assert names("masks") == names("coverage") and len(names("masks")) == stored, (len(names("masks")), len(names("coverage")), stored)
print("kill9: %d masks, each with its coverage" % stored)
PY
grep -c "resumed" "$work/log" | xargs -I{} echo "kill9: {} resumes reported recovery"
echo "kill9: all checks passed ($killed kills)"
