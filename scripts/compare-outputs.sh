#!/usr/bin/env bash
# Shows that two builds of the `wood3d` tool give the same outputs: run it
# before and after a refactor (or between two git revisions built into two
# folders). Takes the two binaries, as the tool's path depends on the tree:
#   scripts/compare-outputs.sh OLD/wood3d NEW/wood3d [WORK_DIR]
# Compared:
#   simulate  every file byte for byte (md5), per specimen, for one seed;
#   process   transforms.json, every field, mask and registered image and
#             volume.nrrd byte for byte (on the same simulated input), for
#             several option sets; report.json less its timings;
#   mesh      every mesh file byte for byte, and the counts the tool prints
#             (its printed times left out), per mesh type and format;
#   analyze   the ccx deck byte for byte, ccx's results (to 1e-12: its
#             threaded solver is not bitwise repeatable) and the printed
#             moduli (with ccx).
# Prints one line per comparison and exits 1 if any differs.
set -uo pipefail
[[ $# -ge 2 ]] || { echo "usage: $0 OLD_WOOD3D NEW_WOOD3D [WORK_DIR]" >&2; exit 2; }
old=$(realpath "$1") new=$(realpath "$2")
for b in "$old" "$new"; do [[ -x $b ]] || { echo "$b: not an executable" >&2; exit 2; }; done
work=${3:-$(mktemp -d)}
mkdir -p "$work"
[[ $# -ge 3 ]] || trap 'rm -rf "$work"' EXIT
failures=0

same() {  # NAME FILE_A FILE_B
  if cmp -s "$2" "$3"; then echo "same     $1"; else echo "DIFFERS  $1"; failures=$((failures + 1)); fi
}
# md5 of every file under a folder, by relative path (NAME DIR_A DIR_B [find -path exclusions...])
same_tree() {
  local name=$1 a=$2 b=$3; shift 3
  local la=$work/tree.a lb=$work/tree.b
  (cd "$a" && find . -type f "$@" -print0 | sort -z | xargs -0 md5sum) >"$la"
  (cd "$b" && find . -type f "$@" -print0 | sort -z | xargs -0 md5sum) >"$lb"
  if cmp -s "$la" "$lb"; then
    echo "same     $name ($(wc -l <"$la") files)"
  else
    echo "DIFFERS  $name:"; diff "$la" "$lb" | head -20 | sed 's/^/         /'
    failures=$((failures + 1))
  fi
}
run() {  # LOG COMMAND...: runs, stops the script if the command fails
  local log=$1; shift
  "$@" >"$log" 2>&1 || { echo "FAILED   $* (see $log)"; tail -5 "$log"; exit 1; }
}
# A report (JSON) less what changes from run to run: times, and the run's
# own folder (the second argument), which becomes DIR.
strip_times() {
  python3 -c '
import json, sys
def timed(k):
    return k.endswith(("_ms", "_s", "_ms_per_section")) or k in ("timings", "seconds")
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not timed(k)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    if isinstance(v, str):
        return v.replace(sys.argv[2], "DIR")
    return v
print(json.dumps(strip(json.load(open(sys.argv[1]))), indent=1, sort_keys=True))
' "$1" "$2"
}

# -- simulate: byte-identical for a seed
for spec in spruce walnut honeycomb; do
  for side in old new; do
    bin=$old; [[ $side == new ]] && bin=$new
    run "$work/sim.$spec.$side.log" "$bin" simulate --specimen "$spec" --sections 10 --seed 11 \
      --width 512 --height 400 --output "$work/sim.$spec.$side"
  done
  same_tree "simulate $spec" "$work/sim.$spec.old" "$work/sim.$spec.new"
done

# -- process: the same input (the old build's simulation) through both
variants=(
  "default|"
  "sauvola|--threshold sauvola"
  "binary-grey|--threshold binary --colour grey --k 0.8"
  "translation-rigid|--motion translation --deformation none"
  "rigid|--motion rigid"
  "global|--elastic global"
  "roi-bin|--roi 40,30,400,320 --bin 2 --no-prefilter"
)
for spec in spruce walnut; do
  for v in "${variants[@]}"; do
    name=${v%%|*} opts=${v#*|}
    for side in old new; do
      bin=$old; [[ $side == new ]] && bin=$new
      # shellcheck disable=SC2086
      run "$work/proc.$spec.$name.$side.log" "$bin" process --input "$work/sim.$spec.old" \
        --output "$work/proc.$spec.$name.$side" $opts
    done
    a=$work/proc.$spec.$name.old b=$work/proc.$spec.$name.new
    same "process $spec $name: transforms.json" "$a/transforms.json" "$b/transforms.json"
    same_tree "process $spec $name: masks" "$a/masks" "$b/masks"
    same_tree "process $spec $name: all but report.json and previews" "$a" "$b" -not -name report.json -not -path './preview/*'
    strip_times "$a/report.json" "$a" >"$work/report.a"; strip_times "$b/report.json" "$b" >"$work/report.b"
    same "process $spec $name: report.json less times" "$work/report.a" "$work/report.b"
  done
done

# -- mesh: on the old build's volume (200 x 160 x 10), per type and format;
# a layer or two per section keeps each mesh to a second or so.
volume=$work/proc.spruce.roi-bin.old/volume.nrrd
meshes=(
  "hex.inp|--type hex --subdivide 2"
  "hex-c3d8i-orient.inp|--type hex --subdivide 2 --c3d8i --orientation --lumen"
  "hex-smooth.vtu|--type hex --subdivide 2 --smooth 3 --roi 0,0,100,80"
  "hex-majority.cdb|--type hex --subdivide 1 --roi 10,10,100,80 --bin 2 --bin-rule majority"
  "tet.msh|--type tet --subdivide 1 --roi 0,0,100,80"
  "tet-quadratic.inp|--type tet --subdivide 1 --quadratic --roi 0,0,60,50"
  "octree.inp|--type octree --subdivide 2 --max-level 3"
  "octree-full.vtu|--type octree --subdivide 2 --balance full --surface-level 0"
)
for m in "${meshes[@]}"; do
  file=${m%%|*} opts=${m#*|}
  for side in old new; do
    bin=$old; [[ $side == new ]] && bin=$new
    mkdir -p "$work/mesh.$side"
    # shellcheck disable=SC2086
    run "$work/mesh.$side/$file.log" "$bin" mesh --volume "$volume" --output "$work/mesh.$side/$file" $opts
    # The printed counts, less times (a number of ms or s) and the folder.
    sed -E -e 's/[0-9.]+ ?(ms|s)\b/T/g' -e "s|$work/mesh.$side|DIR|g" "$work/mesh.$side/$file.log" >"$work/counts.$side"
    strip_times "$work/mesh.$side/$file.report.json" "$work/mesh.$side" >"$work/report.$side"
  done
  same "mesh $file: file" "$work/mesh.old/$file" "$work/mesh.new/$file"
  same "mesh $file: printed counts" "$work/counts.old" "$work/counts.new"
  same "mesh $file: report less times" "$work/report.old" "$work/report.new"
done
same_tree "mesh: every file written but reports" "$work/mesh.old" "$work/mesh.new" -not -name '*.log' -not -name '*.report.json'

# -- analyze (CalculiX): the deck and the moduli, on two small meshes (an
# octree's ties exercise the reaction's shares); skipped without ccx.
if command -v ccx >/dev/null; then
  for m in "hex|--type hex --subdivide 1 --roi 0,0,40,32" "octree|--type octree --subdivide 2 --roi 0,0,48,40 --max-level 2"; do
    name=${m%%|*} opts=${m#*|}
    for side in old new; do
      bin=$old; [[ $side == new ]] && bin=$new
      d=$work/analyze.$side
      mkdir -p "$d"
      # shellcheck disable=SC2086
      run "$d/$name.mesh.log" "$bin" mesh --volume "$volume" --output "$d/$name.inp" $opts
      run "$d/$name.analyze.log" "$bin" analyze --mesh "$d/$name.inp" --test compression-x --output "$d/$name.out"
      sed -e "s|$d|DIR|g" "$d/$name.out/job.inp" >"$work/deck.$side"
      sed -E -e 's/[0-9.]+ ?(ms|s)\b/T/g' -e "s|$d|DIR|g" "$d/$name.analyze.log" >"$work/counts.$side"
    done
    same "analyze $name: deck" "$work/deck.old" "$work/deck.new"
    # ccx's threaded solver is not bitwise repeatable: values that are zero
    # in exact arithmetic come out as +-1e-19 noise, different each run.
    # Its results are compared to 1e-12 of their largest value.
    if python3 -c '
import re, sys
num = re.compile(r"-?\d\.\d+E[-+]\d+")
a, b = ([float(x) for x in num.findall(open(f).read())] for f in sys.argv[1:3])
scale = max([abs(x) for x in a] + [1e-300])
sys.exit(0 if len(a) == len(b) and all(abs(x - y) <= 1e-12 * scale for x, y in zip(a, b)) else 1)
' "$work/analyze.old/$name.out/job.dat" "$work/analyze.new/$name.out/job.dat"; then
      echo "same     analyze $name: job.dat (to 1e-12 of its largest value)"
    else
      echo "DIFFERS  analyze $name: job.dat"; failures=$((failures + 1))
    fi
    same "analyze $name: printed moduli" "$work/counts.old" "$work/counts.new"
  done
else
  echo "skipped  analyze: no ccx (Debian's calculix-ccx)"
fi

if [[ $failures -gt 0 ]]; then echo "$failures comparison(s) differ"; exit 1; fi
echo "all outputs the same"
