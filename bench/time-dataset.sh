#!/usr/bin/env bash
# Dataset throughput and memory: `eyeray dataset` on the near-eye face example (eye with
# lids, lashes, skin; image, labels, truth and sensor frame per sample) at 320 x 240 with 16
# samples per pixel and at 640 x 480 with 64, on 2 threads; then the peak memory (max RSS) of
# runs of 100 and of 1000 small images (64 x 48), which must be the same if memory stays flat.
# Usage: bench/time-dataset.sh [COUNT_320] [COUNT_640] (defaults 20 and 6). Needs GNU time
# (/usr/bin/time, Debian package time).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$PWD/build/eyeray
[ -x "$bin" ] || { echo "time-dataset: build first (bash scripts/setup.sh)" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
spec() {  # spec FILE COUNT WIDTH HEIGHT SPP
  cat > "$1" <<JSON
{"schema": "eyeray.dataset/1", "scene": "$PWD/examples/near-eye-face.json", "count": $2, "seed": 1,
 "parameters": {"eye.gaze.target_mm": {"uniform": [[-350, -250, 1000], [350, 300, 1000]]},
                "eye.pupil_radius_mm": {"truncated_normal": {"mean": 2.2, "sigma": 0.7, "low": 1.0, "high": 3.8}},
                "eyelids.closedness": {"choice": [0.0, 0.1, 0.2, 0.35]},
                "camera.resolution_px": {"list": [[$3, $4]]}, "render.samples_per_pixel": {"list": [$5]}}}
JSON
}
for config in "${1:-20} 320 240 16" "${2:-6} 640 480 64"; do
  read -r count width height spp <<< "$config"
  spec "$out/spec.json" "$count" "$width" "$height" "$spp"
  start=$(date +%s%N)
  "$bin" dataset "$out/spec.json" -o "$out/d_${width}" --threads 2 2>/dev/null
  end=$(date +%s%N)
  awk -v n="$count" -v t=$((end - start)) -v w="$width" -v h="$height" -v s="$spp" \
    'BEGIN { printf "dataset %dx%d %3d spp: %d images in %.1f s, %.3f images/s (%.2f s each)\n", w, h, s, n, t / 1e9, n / (t / 1e9), t / 1e9 / n }'
done
for count in 100 1000; do
  spec "$out/spec.json" "$count" 64 48 2
  /usr/bin/time -f "%M" -o "$out/rss" "$bin" dataset "$out/spec.json" -o "$out/m_$count" --threads 2 2>/dev/null
  echo "dataset of $count images (64x48, 2 spp): max RSS $(tail -1 "$out/rss") kB"
done
