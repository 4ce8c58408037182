#!/usr/bin/env bash
# The Bevy plugin's own cost under callgrind (needs valgrind; not part of CI): instructions per
# run of its systems (sync, step, write back) and of its step alone on 100 arms of entities
# (`bevy/benches/plugin_loop.rs`), each (count over 2000 runs - count over 500) / 1500.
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
