#!/usr/bin/env bash
# Integration test of examples/datasets/parallel-hosts.sh: a dataset in 3 shards run by GNU
# parallel with 3 workers at once on this machine, into one shared directory and into three
# merged afterwards, byte for byte the dataset of one run (diff -r). A real Slurm job array
# needs a running slurmctld and slurmd with munge, which a CI container does not give us;
# GNU parallel exercises the same contract (shards of one spec in separate processes).
# Usage: dataset_parallel.sh EYERAY_CLI SOURCE_DIR
set -euo pipefail
cli=$1; src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/scene.json" <<'JSON'
{"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [48, 36],
  "focal_length_mm": 0.26, "pixel_pitch_um": 3, "f_number": 4},
 "eye": {"pupil_radius_mm": 2.5, "gaze": {"horizontal_deg": 10}},
 "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}],
 "eyelids": {"closedness": 0.1},
 "render": {"samples_per_pixel": 4, "coverage_samples_per_axis": 2}}
JSON
cat > "$tmp/spec.json" <<'JSON'
{"schema": "eyeray.dataset/1", "scene": "scene.json", "count": 9, "seed": 5,
 "parameters": {"eye.gaze.horizontal_deg": {"uniform": [-15, 15]},
                "eyelids.closedness": {"grid": [0.0, 0.2, 0.4]}}}
JSON
"$cli" dataset "$tmp/spec.json" -o "$tmp/whole" --threads 1 2>/dev/null
EYERAY=$cli JOBS=3 SHARED=1 bash "$src/examples/datasets/parallel-hosts.sh" "$tmp/spec.json" "$tmp/shared" 3 "" 1 2>/dev/null
diff -r "$tmp/whole" "$tmp/shared"
EYERAY=$cli JOBS=3 SHARED=0 bash "$src/examples/datasets/parallel-hosts.sh" "$tmp/spec.json" "$tmp/merged" 3 "" 1 2>/dev/null
diff -r "$tmp/whole" "$tmp/merged"
[ -f "$tmp/whole/manifest.jsonl" ] && [ "$(wc -l < "$tmp/whole/manifest.jsonl")" -eq 9 ]
echo "dataset_parallel: 3 workers, shared and merged, identical to one run"
