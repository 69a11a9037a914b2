#!/bin/bash
# Renders the gallery of docs/gallery.md: every example scene and a few telling set-ups, each
# as a strip (frame | labels in colour | truth overlay, half size) in docs/gallery/*.png.
# Usage: bash docs/gallery/make.sh [SPP]   (from the repository's root, after the build;
# EYERAY=path/to/eyeray to use another binary). About 2-5 min on 2 cores at the default 32 spp.
set -euo pipefail
cd "$(dirname "$0")/../.."
eyeray=${EYERAY:-./build/eyeray}
spp=${1:-32}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

shot() {  # NAME SCENE [--set key=value ...]
  local name=$1 scene=$2
  shift 2
  echo "gallery: $name"
  "$eyeray" render "$scene" -o "$work/$name" --spp "$spp" "$@" > /dev/null
  python3 docs/gallery/compose.py "$work/$name" "docs/gallery/$name.png"
}

# Every example.
for scene in examples/*.json examples/setups/*.json; do
  name=$(basename "$scene" .json)
  [[ $scene == examples/setups/* ]] && name=setup-$name
  shot "$name" "$scene"
done
# Telling variations of the set-ups.
shot head-mounted-dark-iris examples/setups/head-mounted.json \
  --set 'render.materials.iris_texture="dark"' --set 'render.materials.iris_melanin=1.0'
shot head-mounted-light-iris examples/setups/head-mounted.json \
  --set 'render.materials.iris_texture="light"' --set 'render.materials.iris_melanin=0.0'
shot head-mounted-wide-pupil examples/setups/head-mounted.json --set 'eye.pupil_radius_mm=3.5'
shot head-mounted-narrow-pupil examples/setups/head-mounted.json --set 'eye.pupil_radius_mm=1.0'
shot head-mounted-looking-down examples/setups/head-mounted.json --set 'eye.gaze.vertical_deg=-20' --set 'eyelids.closedness=0.2'
shot remote-tracker-looking-aside examples/setups/remote-tracker.json --set 'eye.gaze.target_mm=[-300, 60, 600]'
# The bright pupil: the remote tracker's LEDs moved to 12 mm beside its lens (1.1 degrees at the
# eye), inside the fundus's blur cone.
shot remote-tracker-bright-pupil examples/setups/remote-tracker.json \
  --set 'leds.0.position_mm=[-44, -170, 600]' --set 'leds.1.position_mm=[-20, -170, 600]'
echo "gallery: done ($(ls docs/gallery/*.png | wc -l) images)"
