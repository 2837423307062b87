#!/usr/bin/env bash
# wood3dd end to end on the simulated station: 60 bouncy presses give 60
# microtome steps and 60 stored sections with the fixed settings and the
# pipeline's outputs; injected camera timeouts, a frozen frame, a dropped
# frame and a failing disk behave as specified; bad configs are refused
# with the key named; `wood3d anatomy` measures the session's pipeline/
# within the coverage written beside each mask, and across the cuts that
# were not imaged (the faults session; camera timeouts at sections 0 and 2).
# Usage: daemon_session.sh WOOD3DD CONFIG CHECKER WOOD3D
set -u
wood3dd=$1 config=$2 check=$3 wood3d=$4
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

# A config derived from the shipped one: edit(KEY_REGEX, NEW_LINE).
derive() {  # derive OUT sed-expression...
  local out=$1; shift
  cp "$config" "$out"
  sed -i "s/^port = .*/port = 0/" "$out"  # tests run side by side: any free port
  for e in "$@"; do sed -i "$e" "$out"; done
}

# --- 60 presses with contact bounce -------------------------------------
derive "$work/sixty.toml" 's/^presses = .*/presses = 60/' 's/^id = .*/id = "sixty"/' \
  's/^bounce_min = .*/bounce_min = 4/' 's/^bounce_max = .*/bounce_max = 6/'
out=$("$wood3dd" --config "$work/sixty.toml" --data-dir "$work/data" 2>&1) || fail "daemon failed: $out"
grep -q "60 sections stored, 0 missing, 0 presses ignored, 60 microtome steps" <<<"$out" || fail "summary: $out"
s="$work/data/sessions/sixty"
python3 "$check" "$s" --finished >"$work/sixty.json" || fail "session check"
python3 - "$work/sixty.json" "$s" <<'PY' || fail "sixty: contents"
import json, os, sys
r = json.load(open(sys.argv[1])); s = sys.argv[2]
assert r["sections"] == list(range(60)), r
assert r["missing"] == []
side = json.load(open(os.path.join(s, "sections/0042.json")))
assert side["applied_settings"]["gamma"] == 0.6 and side["applied_settings"]["saturation"] == 1.5, side
assert side["times_ms"]["step_done"] - side["times_ms"]["step_pulse"] >= 400, side["times_ms"]  # the microtome's step time
t = json.load(open(os.path.join(s, "pipeline/transforms.json")))
assert len(t["sections"]) == 60, len(t["sections"])
assert sum(1 for x in t["sections"] if x["verdict"] == "failed") == 0
assert len(os.listdir(os.path.join(s, "pipeline/masks"))) == 60
# Beside each mask its coverage: an 8-bit grey PNG of the mask's size, a few KB.
assert sorted(os.listdir(os.path.join(s, "pipeline/coverage"))) == sorted(os.listdir(os.path.join(s, "pipeline/masks")))
def ihdr(path):
    b = open(path, "rb").read(26)
    assert b[:8] == b"\x89PNG\r\n\x1a\n" and b[12:16] == b"IHDR", path
    return int.from_bytes(b[16:20], "big"), int.from_bytes(b[20:24], "big"), b[24], b[25]
for f in os.listdir(os.path.join(s, "pipeline/masks")):
    c = os.path.join(s, "pipeline/coverage", f)
    assert ihdr(c) == ihdr(os.path.join(s, "pipeline/masks", f)) == (1280, 1024, 8, 0), (f, ihdr(c))
    assert os.path.getsize(c) < 16384, (c, os.path.getsize(c))
head = open(os.path.join(s, "pipeline/volume.nrrd"), "rb").read(400).decode("latin-1")
assert "sizes: 1280 1024 60" in head, head
# The live hex mesh (config: bin 16, subdivided to cubes) spans the 60 sections: 0.9 mm of stack.
assert not [f for f in os.listdir(os.path.join(s, "pipeline")) if f.startswith(".")], "temporaries left"
block, zmax, elements = None, 0.0, 0
for line in open(os.path.join(s, "pipeline/mesh.inp")):
    if line.startswith("*"):
        block = line.split(",")[0].strip().upper()
    elif block == "*NODE":
        zmax = max(zmax, float(line.split(",")[3]))
    elif block == "*ELEMENT":
        elements += 1
assert abs(zmax - 0.9) < 1e-9, zmax
assert elements > 10000, elements
PY

# The session measured within the pipeline's coverage, and (a copy without
# coverage/) with the void guessed from the masks: the strips a moved section
# leaves uncovered at the border are far under 0.1 mm², guessed to be lumen.
"$wood3d" anatomy --input "$s/pipeline" --output "$work/anat" >"$work/anat.log" 2>&1 || fail "anatomy: $(cat "$work/anat.log")"
mkdir "$work/guess" && cp -r "$s/pipeline/masks" "$s/pipeline/volume.nrrd" "$work/guess/"
"$wood3d" anatomy --input "$work/guess" --output "$work/anat-guess" >"$work/anat.log" 2>&1 || fail "anatomy, guessed: $(cat "$work/anat.log")"
python3 - "$work/anat/anatomy.json" "$work/anat-guess/anatomy.json" <<'PY' || fail "anatomy within the coverage"
import json, sys
a = json.load(open(sys.argv[1])); g = json.load(open(sys.argv[2]))
assert a["input"]["kind"] == "daemon pipeline" and a["input"]["coverage"] == "pipeline", a["input"]
assert g["input"]["coverage"] == "guessed from the masks", g["input"]
assert a["sections_measured"] == g["sections_measured"] == 60, (a["sections_measured"], g["sections_measured"])
pa, pg = (j["mean_over_sections"]["porosity"]["mean"] for j in (a, g))
ca, cg = (j["mean_over_sections"]["covered_mm2"]["mean"] for j in (a, g))
print("anatomy of 60 station sections: porosity %.4f within the coverage (%.4f mm² covered), %.4f guessed (%.4f mm²)"
      % (pa, ca, pg, cg))
assert ca < cg and pa < pg, (pa, pg, ca, cg)
PY

# --- faults ---------------------------------------------------------------
derive "$work/faults.toml" 's/^presses = .*/presses = 12/' 's/^id = .*/id = "faults"/' \
  's/^camera_timeout_sections = .*/camera_timeout_sections = [3]/' 's/^frozen_sections = .*/frozen_sections = [5]/' \
  's/^dropped_sections = .*/dropped_sections = [7]/' 's/^storage_error_sections = .*/storage_error_sections = [9]/' \
  's/^interval_ms = .*/interval_ms = 8000/'
out=$("$wood3dd" --config "$work/faults.toml" --data-dir "$work/data" 2>&1) || fail "faults run failed: $out"
grep -q "section 0003 missing: cut, not imaged" <<<"$out" || fail "camera timeouts not reported: $out"
grep -q "paused until it can be" <<<"$out" || fail "storage error did not pause: $out"
s="$work/data/sessions/faults"
python3 "$check" "$s" --finished >"$work/faults.json" || fail "faults session check"
python3 - "$work/faults.json" "$s" <<'PY' || fail "faults: contents"
import json, os, sys
r = json.load(open(sys.argv[1])); s = sys.argv[2]
assert r["sections"] == [i for i in range(12) if i != 3], r
assert [m["index"] for m in r["missing"]] == [3] and "timed out" in r["missing"][0]["reason"], r["missing"]
five = json.load(open(os.path.join(s, "sections/0005.json")))["verdicts"]
assert len(five["rejected_frames"]) == 1 and "frozen" in five["rejected_frames"][0], five
seven = json.load(open(os.path.join(s, "sections/0007.json")))["verdicts"]
assert seven["sequence_gap"] == 1, seven
# Section 3 was cut but never imaged: the volume repeats slice 2 for it, so
# that the 11 images fill 12 slices at their own z.
t = json.load(open(os.path.join(s, "pipeline/transforms.json")))
assert len(t["sections"]) == 11, len(t["sections"])
head = open(os.path.join(s, "pipeline/volume.nrrd"), "rb").read(1000).decode("latin-1")
assert "sizes: 1280 1024 12" in head, head
assert "# cut_not_imaged: 0003 " in head, head
PY

# `wood3d anatomy` on the faults session: section 3 (cut, not imaged) is a
# row without measures, and the 3D volume repeats section 2 for it (12 slices).
"$wood3d" anatomy --input "$s/pipeline" --output "$work/anat-faults" >"$work/anat.log" 2>&1 ||
  fail "anatomy of the faults session: $(cat "$work/anat.log")"
grep -q "measured 12 sections (1 cut, not imaged" "$work/anat.log" || fail "anatomy summary: $(cat "$work/anat.log")"
python3 - "$work/anat-faults" <<'PY' || fail "anatomy of the faults session: contents"
import csv, json, os, sys
a = json.load(open(os.path.join(sys.argv[1], "anatomy.json")))
assert a["input"]["not_imaged"] == ["0003"] and a["input"]["sections"] == 12, a["input"]
assert (a["sections_measured"], a["sections_not_imaged"]) == (11, 1), (a["sections_measured"], a["sections_not_imaged"])
assert a["volume"]["voxels"]["size"][2] == 12 and a["volume"]["voxels"]["spacing_um"][2] == 15, a["volume"]["voxels"]
rows = list(csv.DictReader(open(os.path.join(sys.argv[1], "sections.csv"))))
assert [r["source"] for r in rows] == ["%04d.png" % i if i != 3 else "0003 (not imaged)" for i in range(12)], rows
assert rows[3]["porosity"] == rows[3]["ms"] == "" and float(rows[2]["porosity"]) > 0.3, (rows[2], rows[3])
PY

# Camera timeouts at sections 0 and 2: the masks begin at 0001, and the
# stack measured starts there (0000 declared, no row; 0002 a row).
derive "$work/first.toml" 's/^presses = .*/presses = 4/' 's/^id = .*/id = "first"/' \
  's/^camera_timeout_sections = .*/camera_timeout_sections = [0, 2]/' 's/^interval_ms = .*/interval_ms = 8000/'
out=$("$wood3dd" --config "$work/first.toml" --data-dir "$work/data" 2>&1) || fail "first-timeout run failed: $out"
grep -q "2 sections stored, 2 missing" <<<"$out" || fail "first-timeout summary: $out"
s="$work/data/sessions/first"
"$wood3d" anatomy --input "$s/pipeline" --output "$work/anat-first" >"$work/anat.log" 2>&1 ||
  fail "anatomy after a first section not imaged: $(cat "$work/anat.log")"
python3 - "$work/anat-first" "$s" <<'PY' || fail "anatomy after a first section not imaged: contents"
import csv, json, os, sys
assert sorted(os.listdir(os.path.join(sys.argv[2], "pipeline/masks"))) == ["0001.png", "0003.png"]
t = json.load(open(os.path.join(sys.argv[2], "pipeline/transforms.json")))
assert [x["index"] for x in t["sections"]] == [1, 3], t["sections"]  # no record for a cut not imaged
a = json.load(open(os.path.join(sys.argv[1], "anatomy.json")))
assert a["input"]["not_imaged"] == ["0000", "0002"], a["input"]
assert (a["sections_measured"], a["sections_not_imaged"]) == (2, 1) and a["volume"]["voxels"]["size"][2] == 3, a
rows = list(csv.DictReader(open(os.path.join(sys.argv[1], "sections.csv"))))
assert [r["source"] for r in rows] == ["0001.png", "0002 (not imaged)", "0003.png"], rows
PY

# --- bad configs ------------------------------------------------------------
expect_error() {  # expect_error "message part" config-file
  local want=$1 file=$2 out
  out=$("$wood3dd" --config "$file" --data-dir "$work/bad" 2>&1) && fail "accepted $file"
  grep -q -- "$want" <<<"$out" || fail "message for $file lacks '$want': $out"
}
derive "$work/unknown.toml" 's/^exposure_us = /exposur_us = /'
expect_error "unknown key 'camera.exposur_us'" "$work/unknown.toml"
derive "$work/type.toml" 's/^gamma = .*/gamma = "high"/'
expect_error "camera.gamma = 'high': expected a number" "$work/type.toml"
derive "$work/range.toml" 's/^exposure_us = .*/exposure_us = -5/'
expect_error "exposure_us = -5" "$work/range.toml"
derive "$work/species.toml" 's/^species = .*/species = "oak"/'
expect_error 'sim.species = "oak"' "$work/species.toml"
derive "$work/gpio_virtual.toml" 's/^backend = "sim" .*libgpiod.*/backend = "libgpiod"/'
expect_error 'sim.clock = "virtual" needs the simulated camera and GPIO' "$work/gpio_virtual.toml"
derive "$work/gpio_chip.toml" 's/^backend = "sim" .*libgpiod.*/backend = "libgpiod"/' 's/^clock = .*/clock = "real"/' \
  's/^chip = .*/chip = "wood3d-no-chip"/'
expect_error "GPIO chip 'wood3d-no-chip'" "$work/gpio_chip.toml"
derive "$work/v4l2_dev.toml" 's/^backend = "sim" .*v4l2.*/backend = "v4l2"/' 's/^clock = .*/clock = "real"/' \
  's|^device = .*|device = "/dev/wood3d-no-video"|'
expect_error "/dev/wood3d-no-video" "$work/v4l2_dev.toml"
derive "$work/port.toml" 's/^port = 0$/port = 4294975029/'
expect_error "control.port = 4294975029: out of range" "$work/port.toml"
derive "$work/deformation.toml" 's/^deformation = .*/deformation = "wavy"/'
expect_error 'pipeline.deformation = "wavy": expected "none" or "elastic"' "$work/deformation.toml"
derive "$work/grid.toml" 's/^grid_spacing_px = .*/grid_spacing_px = 2/'
expect_error "pipeline.grid_spacing_px = 2" "$work/grid.toml"
# Integers that size or index something are range-checked where they are
# read, combinations before any session folder is made.
derive "$work/presses.toml" 's/^presses = .*/presses = 2147483647/'
expect_error "sim.session.presses = 2147483647: must be between 0 and 1000000" "$work/presses.toml"
derive "$work/script.toml" 's/^presses = .*/presses = 300000/' 's/^interval_ms = .*/interval_ms = 3600000/'
expect_error "sim.session.presses = 300000: times interval_ms = 3600000 is 12500 days of presses" "$work/script.toml"
derive "$work/frozen.toml" 's/^frozen_sections = .*/frozen_sections = [4294967297]/'
expect_error "sim.faults.frozen_sections = \[ 4294967297 \]: expected section indices" "$work/frozen.toml"
derive "$work/pedal.toml" 's/^pedal_line = .*/pedal_line = -5/'
expect_error "gpio.pedal_line = -5: expected a line offset from 0 to 65535" "$work/pedal.toml"
printf '[camera\nwidth = 3\n' >"$work/syntax.toml"
expect_error "syntax.toml:1" "$work/syntax.toml"
expect_error "No such file" "$work/absent.toml"
[ -e "$work/bad/sessions" ] && [ -n "$(ls "$work/bad/sessions")" ] && fail "a bad config left a session behind"
echo "daemon_session: all checks passed"
