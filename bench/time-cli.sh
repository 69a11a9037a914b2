#!/usr/bin/env bash
# Wall-clock timing of the command-line program on the bundled examples (process start,
# scene parsing, ground truth, JSON output), then of `eyeray render` on the default example.
# Usage: bench/time-cli.sh [RUNS] (default 50).
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-50}"
bin=./build/eyeray
[ -x "$bin" ] || { echo "time-cli: build first (bash scripts/setup.sh)" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for scene in examples/*.json; do
  start=$(date +%s%N)
  for ((i = 0; i < runs; i++)); do
    "$bin" truth "$scene" -o "$out/truth.json" 2>/dev/null
  done
  end=$(date +%s%N)
  awk -v s="$scene" -v t=$((end - start)) -v n="$runs" 'BEGIN { printf "%-28s %8.2f ms per run (%d runs)\n", s, t / n / 1e6, n }'
done
# The main job: `eyeray render` of the default example (image, auxiliary images, truth), and
# of the example with the whole face, and of the face in motion (a saccade during the exposure).
for scene in near-eye.json near-eye-face.json saccade-blur.json; do
  for spp in 16 64; do
    start=$(date +%s%N)
    "$bin" render "examples/$scene" -o "$out/render" --spp "$spp" 2>/dev/null
    end=$(date +%s%N)
    awk -v t=$((end - start)) -v s="$spp" -v n="$scene" 'BEGIN { printf "render %-18s --spp %-3d %8.2f s (all outputs)\n", n, s, t / 1e9 }'
  done
done
