#!/usr/bin/env bash
# The Bevy plugin's own cost under callgrind (needs valgrind; not part of CI): instructions per
# run of its systems (sync, step, write back) and of its step alone on 100 arms of entities
# (`bevy/benches/plugin_loop.rs`), each (count over 2000 runs - count over 500) / 1500; then,
# in whole frames of the app (Rapier stepping, so the tensions written back change), each of
# the plugin's systems and the core step inside the step system.
#
#   scripts/plugin_instructions.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/callgrind.sh
cd bevy
bin=$(bench_binary plugin_loop)
step=$(per_iteration 500 2000 "" "$bin" step '{n}')
plugin=$(per_iteration 500 2000 "" "$bin" plugin '{n}')
core=$(per_iteration 500 2000 'rapier_muscles::muscle::set::MuscleSet::step_sets*' "$bin" step '{n}')
echo "step system $step (the core step inside it $core), sync + step + write back $plugin"
awk -v s="$step" -v p="$plugin" -v c="$core" \
    'BEGIN { printf "  plugin cost over the core step: %.1f%% (over the step system: %.1f%%)\n", 100 * (p - c) / c, 100 * (p - s) / s }'
frame() { per_iteration 200 800 "$1" "$bin" frames '{n}'; }
sync=$(frame 'rapier_muscles_bevy::systems::sync_muscles*')
back=$(frame 'rapier_muscles_bevy::systems::write_back*')
step=$(frame 'rapier_muscles_bevy::systems::step_muscles*')
core=$(frame 'rapier_muscles::muscle::set::MuscleSet::step_sets*')
echo "whole frames: sync $sync, write back $back, step system $step (the core step inside it $core)"
awk -v a="$sync" -v b="$back" -v s="$step" -v c="$core" \
    'BEGIN { printf "  plugin cost over the core step: %.1f%% (the systems themselves, not their dispatch)\n", 100 * (a + b + s - c) / c }'
