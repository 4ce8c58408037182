# Helpers of the *_instructions.sh scripts (sourced, not run): instruction counts of a bench
# binary under callgrind, per iteration of its loop.

command -v valgrind >/dev/null || { echo "valgrind is needed (apt install valgrind)" >&2; exit 2; }

# bench_binary NAME [CARGO_ARG...]: builds benches/NAME.rs and prints the path of its executable.
bench_binary() {
    local bin
    bin=$(cargo bench --bench "$@" --no-run 2>&1 | sed -n 's/.*Executable.*(\(.*\)).*/\1/p')
    [ -x "$bin" ] || { echo "could not build benches/$1.rs" >&2; exit 2; }
    echo "$bin"
}

# instructions FUNCTION COMMAND...: the instructions COMMAND runs (inside FUNCTION only, if not
# empty).
instructions() {
    local toggle=()
    if [ -n "$1" ]; then toggle=(--toggle-collect="$1"); fi
    shift
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "${toggle[@]}" "$@" 2>&1 |
        awk '/Collected/ {gsub(",", "", $4); print $4}'
}

# per_iteration SHORT LONG FUNCTION COMMAND...: instructions per iteration, (count with LONG
# iterations - count with SHORT) / (LONG - SHORT), so the set-up cancels; the argument `{n}` of
# COMMAND is the number of iterations.
per_iteration() {
    local short=$1 long=$2 function=$3 a b
    shift 3
    a=$(instructions "$function" "${@/#\{n\}/$short}")
    b=$(instructions "$function" "${@/#\{n\}/$long}")
    echo $(((b - a) / (long - short)))
}

# game_loop_binary impulse|multibody [--f32] [--mujoco]: the arguments of the game-world
# scripts. Sets KIND and MODEL (empty, or `mujoco` for MuJoCo muscles) and builds
# benches/game_loop.rs (the f32 build in target/f32 with --f32) into $bin.
game_loop_binary() {
    local usage="usage: $0 impulse|multibody [--f32] [--mujoco]" build=()
    case "${1:-}" in impulse | multibody) ;; *) echo "$usage" >&2; exit 2 ;; esac
    KIND=$1
    MODEL=
    shift
    for arg in "$@"; do
        case "$arg" in
        --f32) build=(--no-default-features --features f32 --target-dir target/f32) ;;
        --mujoco) MODEL=mujoco ;;
        *) echo "$usage" >&2; exit 2 ;;
        esac
    done
    bin=$(bench_binary game_loop "${build[@]}")
}
