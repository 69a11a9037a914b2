#!/usr/bin/env bash
# An eyeray dataset in N shards with GNU parallel, one shard per job, over the hosts of an
# sshloginfile (one "user@host" per line, ":" for this machine; every host needs this
# checkout, built, at the same path) (docs/datasets.md#gnu-parallel-over-several-hosts).
#   examples/datasets/parallel-hosts.sh SPEC OUT N [SSHLOGINFILE] [THREADS]
# With SHARED=1 (the default) OUT is a directory every host sees (NFS): the shards write into
# it, and a last run here writes the manifest. With SHARED=0 each host writes to a local
# OUT.shard-K, copied back (parallel --return, by rsync) and merged into OUT. JOBS: shards
# run at once per host (default 1); EYERAY: the program (default: this checkout's build).
set -euo pipefail
spec=${1:?spec}; out=${2:?output directory}; shards=${3:?number of shards}
logins=${4:-}; threads=${5:-2}
here=$(cd "$(dirname "$0")/../.." && pwd)
bin=${EYERAY:-$here/build/eyeray}
jobs=${JOBS:-1}
spec=$(realpath "$spec"); out=$(realpath -m "$out")
login_args=()
[ -n "$logins" ] && login_args=(--sshloginfile "$logins")
if [ "${SHARED:-1}" = 1 ]; then
  seq 0 $((shards - 1)) | parallel "${login_args[@]}" --jobs "$jobs" --halt now,fail=1 \
    "$bin" dataset "$spec" -o "$out" --shard {}/"$shards" --threads "$threads"
  "$bin" dataset "$spec" -o "$out"  # every sample complete: renders nothing, writes the manifest
else
  seq 0 $((shards - 1)) | parallel "${login_args[@]}" --jobs "$jobs" --halt now,fail=1 \
    --return "$out.shard-{}" --cleanup \
    "$bin" dataset "$spec" -o "$out.shard-{}" --shard {}/"$shards" --threads "$threads"
  parts=()
  for ((k = 0; k < shards; k++)); do parts+=("$out.shard-$k"); done
  "$bin" dataset merge "${parts[@]}" -o "$out"
fi
