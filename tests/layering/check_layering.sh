#!/usr/bin/env bash
# The layering of eyeray's modules, checked against the compiler (README, "Build graph").
#
# The build compiles each module against a view of include/eyeray/ that holds only the headers
# of the modules it may use (build/module-views/MODULE/eyeray/, made by CMakeLists.txt from
# each module's DEPENDS). This test holds three things, each of which can fail:
#   1. each view allows no more than the documented graph below (written here independently of
#      CMakeLists.txt: a DEPENDS that climbs or crosses the graph fails here);
#   2. every public header compiles alone against its own module's view (a header that
#      includes a module above or beside its own fails, as do missing includes);
#   3. an include of any module outside a view fails to compile (the mechanism works: no
#      relative path or stray include directory lets it through).
# usage: check_layering.sh CXX VIEWS_DIR INCLUDE_DIR [-I... flags for third-party headers]
set -euo pipefail
cxx=$1; views=$2; include=$3; shift 3
extra=("$@")

# The documented graph: each module and every module it may see (itself included).
declare -A allowed=(
  [core]="core"
  [model]="core model"
  [truth]="core model truth"
  [render]="core model render"
  [sensor]="core model sensor"
  [io]="core model io"
  [scene]="core model truth render sensor io scene"
  [exchange]="core model truth render sensor io scene exchange"
  [pipeline]="core model truth render sensor io scene exchange pipeline"
)

failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
probe=$(mktemp -d); trap 'rm -rf "$probe"' EXIT
checks=0

modules=$(ls "$include/eyeray")
for m in $modules; do
  [ -n "${allowed[$m]+x}" ] || fail "module $m (include/eyeray/$m) is not in the documented graph"
done
for m in "${!allowed[@]}"; do
  view="$views/$m/eyeray"
  [ -d "$view" ] || { fail "no view for module $m at $view"; continue; }
  # 1. The view against the documented graph.
  for seen in $(ls "$view"); do
    checks=$((checks + 1))
    [[ " ${allowed[$m]} " == *" $seen "* ]] || fail "module $m sees $seen, which the graph does not allow"
  done
  # 2. Every header of the module alone against its view.
  for h in "$include/eyeray/$m"/*.hpp; do
    checks=$((checks + 1))
    name="eyeray/$m/$(basename "$h")"
    printf '#include "%s"\n' "$name" > "$probe/positive.cpp"
    if ! out=$("$cxx" -std=c++20 -fsyntax-only -I "$views/$m" "${extra[@]}" "$probe/positive.cpp" 2>&1); then
      fail "$name does not compile with only module $m's view: $(echo "$out" | grep -m1 error)"
    fi
  done
  # 3. Any header of a module outside the view is refused.
  for other in $modules; do
    [[ " ${allowed[$m]} " == *" $other "* ]] && continue
    checks=$((checks + 1))
    first=$(ls "$include/eyeray/$other" | head -n1)
    printf '#include "eyeray/%s/%s"\n' "$other" "$first" > "$probe/negative.cpp"
    if "$cxx" -std=c++20 -fsyntax-only -I "$views/$m" "${extra[@]}" "$probe/negative.cpp" > /dev/null 2>&1; then
      fail "module $m can include eyeray/$other/$first"
    fi
  done
done
echo "layering: $checks checks, $failures failures"
[ "$failures" -eq 0 ]
