#!/usr/bin/env bash
# CI's fuzz job (docs/fuzzing.md): runs each libFuzzer target of fuzz/ for a fixed time from
# its committed seed corpus and regression inputs, as many at once as there are cores, and
# fails if any finds a crash, a sanitizer report, an unexpected exception, a hang, a leak or
# runaway memory.
#   bash scripts/fuzz.sh [SECONDS [TARGET...]]    default: 60 s each, every target
# Longer, locally: bash scripts/fuzz.sh 1800 mesh png
# Needs the sanitizer build (scripts/sanitize.sh builds it; this builds only what is missing).
# Inputs that found new coverage are kept in BUILD/fuzz/corpus/TARGET/ (so that a second run
# goes on from there); a finding's input in BUILD/fuzz/artifacts/TARGET/, its log in
# BUILD/fuzz/TARGET.log.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scene dataset sequence mesh png exr)
build=${EYERAY_SANITIZE_BUILD:-build-sanitize}
jobs=${EYERAY_FUZZ_JOBS:-$(nproc)}

if [ ! -f "$build/CMakeCache.txt" ]; then
  echo "fuzz: no sanitizer build in $build; run scripts/sanitize.sh first (or: EYERAY_SANITIZE_BUILD=DIR)" >&2
  exit 1
fi
cmake --build "$build" -j"$(nproc)" --target "${targets[@]/#/fuzz_}"

out=$build/fuzz
rm -rf "$out/tmp"
mkdir -p "$out/tmp"
# The sanitizers as in scripts/sanitize.sh; a report ends the fuzzer (a finding).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0}
export TMPDIR=$PWD/$out/tmp  # the targets' scratch directories

# The largest input worth trying, per target (the seeds are far smaller).
declare -A max_len=([scene]=4096 [dataset]=4096 [sequence]=4096 [mesh]=8192 [png]=4096 [exr]=8192)

run() {
  local t=$1 dict=() dirs=("$out/corpus/$t" "fuzz/corpus/$t")
  # A finding counts in the run that found it: earlier runs' inputs are moved aside, not lost.
  if [ -n "$(ls -A "$out/artifacts/$t" 2>/dev/null)" ]; then
    mkdir -p "$out/artifacts-earlier/$t"
    mv "$out/artifacts/$t" "$out/artifacts-earlier/$t/$(date +%Y%m%d-%H%M%S)-$$"
  fi
  mkdir -p "$out/corpus/$t" "$out/artifacts/$t"
  [ -f "fuzz/$t.dict" ] && dict=(-dict="fuzz/$t.dict")
  [ -d "fuzz/regressions/$t" ] && dirs+=("fuzz/regressions/$t")
  # -timeout: one input taking longer is a hang; -rss_limit_mb: the process's memory.
  "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 -max_len="${max_len[$t]}" \
    -print_final_stats=1 -artifact_prefix="$out/artifacts/$t/" "${dict[@]}" \
    "${dirs[@]}" < /dev/null > "$out/$t.log" 2>&1
}

start=$SECONDS
failed=()
pids=()
names=()
wait_one() {
  local pid=${pids[0]} t=${names[0]}
  pids=("${pids[@]:1}")
  names=("${names[@]:1}")
  if ! wait "$pid"; then failed+=("$t"); fi
}
echo "fuzz: ${targets[*]}: $seconds s each, $jobs at a time"
for t in "${targets[@]}"; do
  run "$t" &
  pids+=($!)
  names+=("$t")
  [ ${#pids[@]} -lt "$jobs" ] || wait_one
done
while [ ${#pids[@]} -gt 0 ]; do wait_one; done

printf '%-9s %12s %8s %8s %6s  %s\n' target execs exec/s corpus cov result
for t in "${targets[@]}"; do
  log=$out/$t.log
  stat() { sed -n "s/^stat::$1: *//p" "$log" | tail -n1; }
  execs=$(stat number_of_executed_units)
  rate=$(stat average_exec_per_sec)
  cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -n1 | cut -d' ' -f2)
  units=$(find "$out/corpus/$t" -type f | wc -l)
  artifacts=$(find "$out/artifacts/$t" -type f | wc -l)
  result=ok
  if [[ " ${failed[*]} " == *" $t "* ]] || [ "$artifacts" -gt 0 ]; then result=FINDING; fi
  printf '%-9s %12s %8s %8s %6s  %s\n' "$t" "${execs:--}" "${rate:--}" "$units" "${cov:--}" "$result"
done
echo "fuzz: $((SECONDS - start)) s"

status=0
for t in "${targets[@]}"; do
  artifacts=$(find "$out/artifacts/$t" -type f)
  if [[ " ${failed[*]} " == *" $t "* ]] || [ -n "$artifacts" ]; then
    status=1
    echo
    echo "fuzz: FINDING in $t; the end of $out/$t.log:"
    grep -v '^#[0-9]' "$out/$t.log" | tail -n 60
    for a in $artifacts; do
      echo "fuzz: input: $a"
      echo "  replay it: $build/fuzz/fuzz_$t $a   (or, without libFuzzer: $build/fuzz/fuzz_replay_$t $a)"
      echo "  once fixed, keep it as a regression test: cp $a fuzz/regressions/$t/<what-it-is>"
    done
  fi
done
exit "$status"
