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
source scripts/callgrind.sh
bin=$(bench_binary step_loop)
ARM=$1 MODE=$2
moving=("${@:3}")

# per_step [FUNCTION]: instructions per step (inside FUNCTION only, if given)
per_step() {
    per_iteration 500 2500 "${1:-}" "$bin" "$ARM" "$MODE" '{n}' "${moving[@]}"
}

step=$(per_step)
echo "$ARM $MODE${moving[*]:+ ${moving[*]}}: $step instructions per step"
case $MODE in
muscles | body-forces)
    muscles=$(per_step 'rapier_muscles::muscle::set::MuscleSet::step*')
    world=$(per_step '*PhysicsWorld::step')
    echo "  MuscleSet::step $muscles, PhysicsWorld::step $world: muscle share" \
        "$(awk -v m="$muscles" -v w="$world" 'BEGIN { printf "%.1f%%", 100 * m / (m + w) }')"
    ;;
esac
