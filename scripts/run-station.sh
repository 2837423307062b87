#!/usr/bin/env bash
# The README's run command: the station on its simulated hardware (the
# embedded default). Installs what is missing, builds, then starts wood3dd
# with config/sim.toml: it opens a session and plays 40 foot-pedal presses
# with contact bounce; each steps the simulated microtome, captures a section
# of Norway spruce at the paper's fixed camera settings, stores it crash-safe
# and feeds it to the section pipeline on its own thread. Run it again after
# interrupting it (Ctrl-C) and the session resumes where it stopped.
# Usage: run-station.sh [DATA_DIR]   (default: runs/station)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build=${WOOD3D_BUILD_DIR:-build}
data=${1:-runs/station}
mkdir -p "$data"
"$build/daemon/wood3dd" --config config/sim.toml --data-dir "$data"
session=$(ls -d "$data"/sessions/*/ | sort | tail -1)
echo
echo "Results in ${session}:"
echo "  sections/NNNN.png    the captured sections (1280x1024 RGB, lossless), as stored durably"
echo "  sections/NNNN.json   per section: requested and applied settings, pedal/step/exposure times, verdicts"
echo "  manifest.jsonl       one line per cut, stored or missing section, each with its checksum"
echo "  pipeline/            masks/NNNN.png (255 = wall), coverage/NNNN.png (255 where the section is),"
echo "                       fields/NNNN.nrrd (each section's distortion beyond the affine), transforms.json,"
echo "                       volume.nrrd (0 lumen, 1 wall), mesh.inp (the hex mesh grown section by section,"
echo "                       for CalculiX/Abaqus)"
echo "For the offline pipeline with previews and a full report:"
echo "  $build/cli/wood3d process --input ${session}sections --output ${session%/}.processed"
echo "The wood anatomy of the session (per section, per lumen and in 3D, with plots):"
echo "  $build/cli/wood3d anatomy --input ${session}pipeline --output ${session%/}.anatomy"
echo "A mesh of a region of the volume, and the solver on it (about a minute):"
echo "  $build/cli/wood3d mesh --volume ${session}pipeline/volume.nrrd --type octree --roi 384,320,512,384 --bin 8 --output ${session%/}.octree.inp"
echo "  $build/cli/wood3d analyze --mesh ${session%/}.octree.inp --test compression-z --E 10000 --nu 0.3"
