#!/usr/bin/env bash
# `simulate` and `process` per-section times of two builds of the `wood3d`
# tool, side by side: the two binaries run alternately (A B A B ...) on one
# core, each round beside a fixed reference (bench_render's plain spruce
# section, one binary for every round) that shows how fast the machine was
# just then. `process` reads one input for both builds (simulated once, by
# the second binary), so only the code differs.
#   scripts/time-before-after.sh BEFORE/wood3d AFTER/wood3d BENCH_RENDER [SECTIONS] [ROUNDS] [CPU]
# defaults: 40 sections, 3 rounds, CPU 1. Prints one line per run and a
# table of medians over the rounds (Markdown). Per section:
#   simulate  wall and CPU (user + system) time of the whole command / sections;
#   process   the same, and report.json's medians: total (read + pipeline
#             + write), pipeline (the stages), read, write;
#   reference bench_render BM_RenderSection/0/0 (ms, real time).
set -euo pipefail
[[ $# -ge 3 ]] || { echo "usage: $0 BEFORE_WOOD3D AFTER_WOOD3D BENCH_RENDER [SECTIONS] [ROUNDS] [CPU]" >&2; exit 2; }
before=$(realpath "$1") after=$(realpath "$2") bench=$(realpath "$3")
sections=${4:-40} rounds=${5:-3} cpu=${6:-1}
for b in "$before" "$after" "$bench"; do [[ -x $b ]] || { echo "$b: not an executable" >&2; exit 2; }; done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
pin=(taskset -c "$cpu")

# Runs a command (its output dropped); prints its wall and CPU (user + system) seconds.
timed() {
  python3 -c '
import resource, subprocess, sys, time
t = time.monotonic()
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL)
u = resource.getrusage(resource.RUSAGE_CHILDREN)
print("%.3f %.3f" % (time.monotonic() - t, u.ru_utime + u.ru_stime))' "$@"
}

reference() {
  "${pin[@]}" "$bench" --benchmark_filter='BM_RenderSection/0/0' --benchmark_min_time=2 --benchmark_format=json 2>/dev/null |
    python3 -c '
import json, sys
b = json.load(sys.stdin)["benchmarks"][0]
print("%.1f" % (b["real_time"] * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b["time_unit"]]))'
}

# One run's figures as a row of the results: SIDE ROUND SIM_WALL SIM_CPU PROC_WALL PROC_CPU REPORT
row() {
  python3 -c '
import json, statistics, sys
side, r, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
runs = [1000 * float(x) / n for x in sys.argv[4:8]]
rep = json.load(open(sys.argv[8]))
stage = lambda k: statistics.median(s["timings_ms"][k] for s in rep["sections"])
s = rep["summary"]
row = runs + [s["total_ms_per_section"]["median"], s["pipeline_ms_per_section"]["median"], stage("read"), stage("write")]
print("\t".join([side, r] + ["%.1f" % v for v in row]))' "$1" "$2" "$sections" "${@:3}"
}

# The process input, simulated once.
"${pin[@]}" "$after" simulate --specimen spruce --sections "$sections" --seed 1 --output "$work/input" >/dev/null

results=$work/results.tsv
for ((r = 1; r <= rounds; ++r)); do
  ref=$(reference)
  echo "round $r: reference bench_render $ref ms"
  printf 'ref\t%s\t%s\n' "$r" "$ref" >>"$results"
  for side in before after; do
    bin=$before
    [[ $side == after ]] && bin=$after
    read -r sim_wall sim_cpu < <(timed "${pin[@]}" "$bin" simulate --specimen spruce --sections "$sections" --seed 1 \
      --output "$work/sim-$side-$r")
    read -r proc_wall proc_cpu < <(timed "${pin[@]}" "$bin" process --input "$work/input" --output "$work/proc-$side-$r")
    row "$side" "$r" "$sim_wall" "$sim_cpu" "$proc_wall" "$proc_cpu" "$work/proc-$side-$r/report.json" >>"$results"
    tail -1 "$results" | awk -F'\t' '{printf "  %-6s simulate %s ms/section wall, %s CPU; process %s wall, %s CPU; report: total %s, pipeline %s, read %s, write %s (medians)\n", $1, $3, $4, $5, $6, $7, $8, $9, $10}'
    rm -rf "$work/sim-$side-$r" "$work/proc-$side-$r"
  done
done

python3 - "$results" "$sections" "$rounds" <<'EOF'
import statistics, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1])]
ref = [float(r[2]) for r in rows if r[0] == "ref"]
cols = ["simulate, wall", "simulate, CPU", "process, wall", "process, CPU",
        "process: read + pipeline + write (report.json median)", "process: pipeline stages (report.json median)",
        "process: read (report.json median)", "process: write (report.json median)"]
med = {side: [statistics.median(float(r[2 + i]) for r in rows if r[0] == side) for i in range(len(cols))]
       for side in ("before", "after")}
print(f"\n{sys.argv[2]} sections of spruce 1280x1024, {sys.argv[3]} rounds ABAB on one core; medians of the rounds\n")
print("| ms per section | before | after | after / before |")
print("|---|---|---|---|")
for i, c in enumerate(cols):
    b, a = med["before"][i], med["after"][i]
    print(f"| {c} | {b:.1f} | {a:.1f} | {a / b:.2f} |")
print(f"| reference: bench_render, plain spruce section | {' / '.join(f'{x:.1f}' for x in ref)} (rounds) | | |")
EOF
