#!/usr/bin/env bash
# How fast could surface-rain render end to end if its water cost nothing to light?
#
# Builds splash three times from this checkout's HEAD, in a scratch worktree: as it is, with the
# water's fragment shader replaced by one that writes a constant colour, and by one that only
# samples the slope texture (the first thing any lit water must do) and writes it. Geometry,
# the kept sky and pool, readback, PNG encoding and fsyncs are unchanged. Then renders
# `surface-rain --frames 150` at 1280×720 with each, alternating, ROUNDS times (default 3), and
# prints each run's draw, encode and frames/s lines from `--stats`. The stand-in shaders read
# the slope sampler and every varying (scaled to nothing), so every uniform the pipeline looks
# up stays in the program and the Rust side needs no change; the rest are baked constants.
#
#   bash benches/surface-floor.sh            # ~6 min on 2 cores, most of it building
#
# Needs git, cargo and what `splash render` needs. Leaves nothing behind but its scratch folder
# (removed at exit).
set -euo pipefail
repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
rounds=${ROUNDS:-3}
scratch=$(mktemp -d)
cleanup() {
    git -C "$repo" worktree remove --force "$scratch/src" >/dev/null 2>&1 || true
    rm -rf "$scratch"
}
trap cleanup EXIT
git -C "$repo" worktree add --detach "$scratch/src" HEAD >/dev/null
export CARGO_TARGET_DIR=$scratch/target
frag=$scratch/src/shaders/surface.frag
cp "$frag" "$scratch/surface.frag"

# Keeps every uniform and varying alive (what any lit water reads), at the cost of a few
# operations a pixel.
keep='float keep = float(textureSize(u_slopes, 0).x) + v_uv.x + v_world.x + v_view.x;'
declare -A body=(
    [constant]="void main() { $keep frag_colour = vec4(u_colour + vec3(1e-9 * keep), 1.0); }"
    [slopes]="void main() { $keep vec2 s = textureLod(u_slopes, v_uv, 0.0).rg; frag_colour = vec4(u_colour + vec3(s, 1e-9 * keep), 1.0); }"
)

build() { # build NAME: the worktree's shader as it stands, copied to $scratch/NAME
    (cd "$scratch/src" && cargo build --release --quiet)
    cp "$CARGO_TARGET_DIR/release/splash" "$scratch/$1"
}
echo "building the three binaries from $(git -C "$repo" rev-parse --short HEAD) …"
build lit
for name in constant slopes; do
    sed '/^void main() {/,$d' "$scratch/surface.frag" > "$frag"
    echo "${body[$name]}" >> "$frag"
    build "$name"
done

for round in $(seq "$rounds"); do
    for name in lit constant slopes; do
        out=$scratch/out-$name-$round
        stats=$("$scratch/$name" render surface-rain --frames 150 --width 1280 --height 720 \
            --stats --out "$out" 2>&1) || { echo "$name: $stats" >&2; exit 1; }
        line=$(grep -E '^(draw|encode|wall) ' <<<"$stats" | sed 's/  */ /g; s/ (CPU[^)]*)//' | paste -sd';')
        printf 'round %s %-9s %s\n' "$round" "$name" "$line"
        rm -rf "$out"
    done
done
