#!/usr/bin/env bash
# Instructions per frame of the game world (`benches/game_loop.rs`) under callgrind (needs
# valgrind; not part of CI).
#
#   scripts/game_instructions.sh impulse|multibody [--f32] [--mujoco]
#
# Prints, per frame: the muscle-driven frame, its muscle step (`MuscleSet::step_sets`) and
# Rapier's step inside it, the frame driven by hand-written torques and Rapier's step inside
# that, and the two ratios BENCHMARKS.md tracks. Each figure is (count over 400 frames - count
# over 100 frames) / 300, so the world's set-up and warm-up cancel. `--f32` counts the f32 build
# (what games use; in target/f32); `--mujoco` builds the arms with MuJoCo muscles.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/callgrind.sh
game_loop_binary "$@"

# per_frame MODE [FUNCTION]: instructions per frame (inside FUNCTION only, if given)
per_frame() {
    per_iteration 100 400 "${2:-}" "$bin" "$KIND" "$1" '{n}' $MODEL
}

frame=$(per_frame muscles)
muscles=$(per_frame muscles 'rapier_muscles::muscle::set::MuscleSet::step_sets*')
rapier=$(per_frame muscles '*PhysicsWorld::step')
torques=$(per_frame torques)
torques_rapier=$(per_frame torques '*PhysicsWorld::step')
echo "$KIND${MODEL:+ $MODEL}: frame $frame (muscle step $muscles, Rapier $rapier)," \
    "hand torques $torques (Rapier $torques_rapier)"
awk -v f="$frame" -v m="$muscles" -v t="$torques" \
    'BEGIN { printf "  muscle step / frame %.1f%%, frame / hand torques %.3f\n", 100 * m / f, f / t }'
