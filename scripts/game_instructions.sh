#!/usr/bin/env bash
# Instructions per frame of the game world (`benches/game_loop.rs`) under callgrind (needs
# valgrind; not part of CI).
#
#   scripts/game_instructions.sh impulse|multibody
#
# Prints, per frame: the muscle-driven frame, its muscle step (`MuscleSet::step_sets`) and
# Rapier's step inside it, the frame driven by hand-written torques, and the two ratios of
# issue 20 item 7. Each figure is (count over 400 frames - count over 100 frames) / 300, so the
# world's set-up and warm-up cancel.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ne 1 ]; then
    echo "usage: $0 impulse|multibody" >&2
    exit 2
fi
command -v valgrind >/dev/null || { echo "valgrind is needed (apt install valgrind)" >&2; exit 2; }
bin=$(cargo bench --bench game_loop --no-run 2>&1 | sed -n 's/.*Executable.*(\(.*\)).*/\1/p')
[ -x "$bin" ] || { echo "could not build benches/game_loop.rs" >&2; exit 2; }
KIND=$1

# count MODE FRAMES [FUNCTION]: instructions over FRAMES frames (inside FUNCTION only, if given)
count() {
    local toggle=()
    if [ -n "${3:-}" ]; then toggle=(--toggle-collect="$3"); fi
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "${toggle[@]}" \
        "$bin" "$KIND" "$1" "$2" 2>&1 | awk '/Collected/ {gsub(",", "", $4); print $4}'
}
per_frame() {
    local a b
    a=$(count "$1" 100 "${2:-}")
    b=$(count "$1" 400 "${2:-}")
    echo $(((b - a) / 300))
}

frame=$(per_frame muscles)
muscles=$(per_frame muscles 'rapier_muscles::muscle::set::MuscleSet::step_sets*')
rapier=$(per_frame muscles '*PhysicsWorld::step')
torques=$(per_frame torques)
echo "$KIND: frame $frame (muscle step $muscles, Rapier $rapier), hand torques $torques"
awk -v f="$frame" -v m="$muscles" -v t="$torques" \
    'BEGIN { printf "  muscle step / frame %.1f%%, frame / hand torques %.3f\n", 100 * m / f, f / t }'
