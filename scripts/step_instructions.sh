#!/usr/bin/env bash
# Instructions per step of `benches/step_loop.rs` under callgrind (needs valgrind; not part of CI).
#
#   scripts/step_instructions.sh ARM MODE [--moving]
#
# ARM is a preset (one-dof, two-dof, ...) or chain-N; MODE is one of step_loop's modes (rapier,
# rapier-at-rest, touch, torques, muscles, body-forces; without --moving the muscle modes count
# resting steps, after step_loop has settled the arm). Prints the instructions of one whole step
# and, for the muscle modes, of `MuscleSet::step` and of Rapier's `PhysicsWorld::step` inside it.
# Each figure is (count over 2500 steps - count over 500 steps) / 2000, so the set-up cancels.
# Counts are exact for one binary; between builds they can move by about 1% (heap layout changes
# the paths libc's memcpy/memset take), so compare figures from one build only.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
    echo "usage: $0 ARM MODE [--moving]" >&2
    exit 2
fi
command -v valgrind >/dev/null || { echo "valgrind is needed (apt install valgrind)" >&2; exit 2; }
bin=$(cargo bench --bench step_loop --no-run 2>&1 | sed -n 's/.*Executable.*(\(.*\)).*/\1/p')
[ -x "$bin" ] || { echo "could not build benches/step_loop.rs" >&2; exit 2; }

# count STEPS [FUNCTION]: instructions collected over STEPS steps (inside FUNCTION only, if given)
count() {
    local toggle=()
    if [ -n "${2:-}" ]; then toggle=(--toggle-collect="$2"); fi
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "${toggle[@]}" \
        "$bin" "$ARM" "$MODE" "$1" $MOVING 2>&1 | awk '/Collected/ {gsub(",", "", $4); print $4}'
}
per_step() {
    local a b
    a=$(count 500 "${1:-}")
    b=$(count 2500 "${1:-}")
    echo $(((b - a) / 2000))
}

ARM=$1 MODE=$2 MOVING=${3:-}
step=$(per_step)
echo "$ARM $MODE $MOVING: $step instructions per step"
case $MODE in
muscles | body-forces)
    muscles=$(per_step 'rapier_muscles::muscle::set::MuscleSet::step*')
    world=$(per_step '*PhysicsWorld::step')
    echo "  MuscleSet::step $muscles, PhysicsWorld::step $world: muscle share" \
        "$(awk -v m="$muscles" -v w="$world" 'BEGIN { printf "%.1f%%", 100 * m / (m + w) }')"
    ;;
esac
