#!/usr/bin/env bash
# Integration test of examples/datasets/slurm-array.sh on a real Slurm: a single-node cluster
# (munge, slurmctld, slurmd from Debian's slurm-wlm) started here under a private directory,
# a 3-task job array writing one dataset's shards into one directory, then the finishing run
# that writes the manifest; the result must be byte for byte the dataset of one run
# (diff -r). Needs root (slurmd runs the jobs as their user); the daemons are stopped on exit.
# Usage: dataset_slurm.sh EYERAY_CLI SOURCE_DIR
set -euo pipefail
cli=$1; src=$2
[ "$(id -u)" -eq 0 ] || { echo "dataset_slurm: needs root (the README's commands run as root)" >&2; exit 1; }
for tool in munged slurmctld slurmd sbatch sinfo; do
  command -v "$tool" > /dev/null || { echo "dataset_slurm: $tool missing (scripts/setup.sh installs slurm-wlm and munge)" >&2; exit 1; }
done
tmp=$(mktemp -d)
d=$tmp/slurm
stop() {
  pkill -f "$d/slurm.conf" 2>/dev/null || true
  pkill -f "$d/munge/munge.socket" 2>/dev/null || true
  sleep 0.5
  rm -rf "$tmp"
}
trap stop EXIT
mkdir -p "$d"/{state,spool,log,munge,run}
host=$(hostname -s)
head -c 1024 /dev/urandom > "$d/munge/munge.key"
chmod 600 "$d/munge/munge.key"
munged --key-file="$d/munge/munge.key" --socket="$d/munge/munge.socket" --pid-file="$d/munge/munged.pid" \
  --log-file="$d/log/munged.log" --seed-file="$d/munge/seed" --force
port=$((20000 + $$ % 9000 * 2))
memory_mb=$(( $(awk '/MemTotal/ { print $2 }' /proc/meminfo) / 1024 / 2 ))
cat > "$d/slurm.conf" <<CONF
ClusterName=eyeraytest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$d/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/run/slurmctld.pid
SlurmdPidFile=$d/run/slurmd.pid
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
SlurmctldPort=$port
SlurmdPort=$((port + 1))
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$(nproc) RealMemory=$memory_mb State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$d/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
up=0
for _ in $(seq 1 100); do
  if sinfo -h -o %T 2>/dev/null | grep -qE "idle|mix|alloc"; then up=1; break; fi
  sleep 0.2
done
if [ "$up" != 1 ]; then echo "dataset_slurm: Slurm did not come up" >&2; tail -n 20 "$d"/log/*.log >&2; exit 1; fi

cat > "$tmp/scene.json" <<'JSON'
{"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [48, 36],
  "focal_length_mm": 0.26, "pixel_pitch_um": 3, "f_number": 4},
 "eye": {"pupil_radius_mm": 2.5, "gaze": {"horizontal_deg": 10}},
 "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}],
 "eyelids": {"closedness": 0.1},
 "render": {"samples_per_pixel": 4, "coverage_samples_per_axis": 2}}
JSON
cat > "$tmp/spec.json" <<'JSON'
{"schema": "eyeray.dataset/1", "scene": "scene.json", "count": 9, "seed": 6,
 "parameters": {"eye.gaze.horizontal_deg": {"uniform": [-15, 15]},
                "eye.gaze.vertical_deg": {"normal": {"mean": 0, "sigma": 4}}}}
JSON
"$cli" dataset "$tmp/spec.json" -o "$tmp/whole" --threads 1 2>/dev/null
# The job array as documented (docs/datasets.md), on this small node: one CPU and little
# memory per task, logs out of the way.
(cd "$src" && SPEC=$tmp/spec.json OUT=$tmp/slurm-out EYERAY=$cli \
  timeout 600 sbatch --wait --quiet --array=0-2 --cpus-per-task=1 --mem=200M --export=ALL \
  --output="$tmp/task-%a.log" examples/datasets/slurm-array.sh)
for k in 0 1 2; do grep -q "shard $k/3: rendered 3" "$tmp/task-$k.log" || { echo "task $k:"; cat "$tmp/task-$k.log"; exit 1; }; done
"$cli" dataset "$tmp/spec.json" -o "$tmp/slurm-out" 2>/dev/null  # renders nothing; writes the manifest if none did
diff -r "$tmp/whole" "$tmp/slurm-out"
echo "dataset_slurm: a 3-task Slurm job array gave the dataset of one run"
