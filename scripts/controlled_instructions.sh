#!/usr/bin/env bash
# Instructions per frame of 100 arms held at goals (`benches/common/controlled.rs`, run by
# `benches/game_loop.rs`) under callgrind (needs valgrind; not part of CI).
#
#   scripts/controlled_instructions.sh second|frame [--f32]
#
# Prints, per frame, with goals that change every second or every frame: the arms held by
# their muscles and a goal controller each (and the controller's solves and syncs inside), the
# same arms held by Rapier's motors, and their ratio. Each figure is (count over 400 frames -
# count over 100 frames) / 300, so the worlds' set-up cancels.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/callgrind.sh
usage="usage: $0 second|frame [--f32]"
case "${1:-}" in second | frame) ;; *) echo "$usage" >&2; exit 2 ;; esac
motion=$1
shift
game_loop_binary impulse "$@"

per_frame() {
    per_iteration 100 400 "${2:-}" "$bin" impulse "$1" '{n}'
}

held=$(per_frame "held-$motion")
solves=$(per_frame "held-$motion" '*GoalController::solve_goals')
syncs=$(per_frame "held-$motion" '*GoalController::sync')
motors=$(per_frame "motors-$motion")
echo "goals every $motion: muscles and controller $held (solves $solves, syncs $syncs), motors $motors"
awk -v h="$held" -v m="$motors" 'BEGIN { printf "  muscles and controller / motors %.3f\n", h / m }'
