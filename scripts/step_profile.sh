#!/usr/bin/env bash
# Where the muscle step of the game world (`benches/game_loop.rs`) spends its instructions, per
# frame, by source file, under callgrind (needs valgrind; not part of CI).
#
#   scripts/step_profile.sh impulse|multibody [--f32]
#
# Files are grouped in three: the model's arithmetic (the Hill step, path geometry, the hinge
# paths' joint-space geometry, vector and float maths), Rapier's own code (lookups in its sets,
# joint access), and the rest (the set's bookkeeping: iteration, indexing, checks, and the code
# inlined into the rest of `actuation/`, which holds the routes, the joint sums and the motor
# values too). The first two are what any
# implementation of this step runs: the floor BENCHMARKS.md compares the step with. Each figure
# is (count over 200 frames - count over 50 frames) / 150, so set-up and warm-up cancel.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/callgrind.sh
game_loop_binary "$@"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# by_file FRAMES: "file instructions" lines, self cost inside the muscle step.
by_file() {
    valgrind --tool=callgrind --callgrind-out-file="$out/cg" \
        --toggle-collect='rapier_muscles::muscle::set::MuscleSet::step_sets*' \
        "$bin" "$KIND" muscles "$1" >/dev/null 2>&1
    callgrind_annotate --auto=no --threshold=100 "$out/cg" |
        awk '/^ *[0-9,]+ +\(/ && /:/ {
            count = $1; gsub(",", "", count)
            line = $0; sub(/^ *[0-9,]+ +\([^)]*\) +/, "", line)
            split(line, parts, ":"); sum[parts[1]] += count
        }
        END { for (f in sum) print f, sum[f] }' | sort
}

by_file 50 >"$out/short"
by_file 200 >"$out/long"
join -a 2 -e 0 -o 0,1.2,2.2 "$out/short" "$out/long" |
    awk -v src="$PWD/src/" -v kind="$KIND${2:+ $2}" '
    function group(f) {
        if (f ~ /rapier2d/) return "Rapier"
        if (f ~ /glam/ || f ~ /ieee754/ || f ~ /core\/src\/(ops\/arith|num\/f(32|64))\.rs$/) return "arithmetic"
        # Files of this crate (paths relative to it, or absolute).
        if (index(f, src) == 1) f = "src/" substr(f, length(src) + 1)
        # math.rs is left out: its finiteness checks are bookkeeping.
        if (f ~ /^src\/(hill|path|actuation\/hinge_path)\.rs$/) return "arithmetic"
        return "bookkeeping"
    }
    {
        n = ($3 - $2) / 150; g = group($1); total += n; part[g] += n
        name = $1; sub(/.*\/src\//, "", name)
        if (n >= 500) printf "%-12s %8.0f  %s\n", g, n, name | "sort -k1,1 -k2,2nr"
    }
    END {
        close("sort -k1,1 -k2,2nr")
        printf "%s: muscle step %.0f per frame:", kind, total
        printf " arithmetic %.0f, Rapier %.0f, bookkeeping %.0f\n", part["arithmetic"], part["Rapier"], part["bookkeeping"]
    }'
