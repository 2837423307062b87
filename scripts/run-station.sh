#!/usr/bin/env bash
# The README's run command: the station on its simulated hardware (the
# embedded default). Installs what is missing, builds, then plays a session:
# 40 foot-pedal presses with contact bounce, each stepping the simulated
# microtome and capturing a section of Norway spruce at the paper's fixed
# camera settings, written with exact ground truth.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build=${WOOD3D_BUILD_DIR:-build}
out=${1:-runs/spruce-session}
specimen=${WOOD3D_SPECIMEN:-spruce}
sections=${WOOD3D_SECTIONS:-40}
mkdir -p "$(dirname "$out")"
"$build/daemon/wood3d" simulate --specimen "$specimen" --sections "$sections" --seed 1 --output "$out" --force
# ... and the section pipeline over what was captured.
"$build/daemon/wood3d" process --input "$out" --output "$out.processed" --force
echo
echo "Results in $out/:"
echo "  $out/NNNN.png                 captured sections (1280x1024 RGB, 0.47 um/px, 15 um apart)"
echo "  $out/truth/NNNN_labels.png    ground truth: 255 = cell wall, 0 = lumen"
echo "  $out/truth/NNNN_defects.png   where a defect corrupts a section (only where there is one)"
echo "  $out/manifest.json            settings, disturbances, and per section its true transforms"
echo "Pipeline results in $out.processed/:"
echo "  registered/ masks/            each section in section 0's frame, and its wall mask"
echo "  transforms.json report.json   per-section transforms, confidence, verdicts, thresholds, timings"
echo "  volume.nrrd                   the label volume (0 lumen, 1 wall), spacing in um"
echo "  preview/                      overlays before/after registration, contours, a plot of the stack"
