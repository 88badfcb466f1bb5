#!/usr/bin/env bash
# `vsi render` end to end at an earlier commit and at the working tree, back to back on the
# same inputs, so that the ratio between them means something on a shared machine.
#
#   bench/compare_commits.sh BASE_REV [--runs N] [--eyes normal,keratoconus]
#                            [--modes colour,mono] [--photo]
#
# Builds BASE_REV (release) in a git worktree under target/compare-base with its own target
# folder, and the working tree as usual. Writes the ground-plane scene of docs/benchmarks.md
# (1920 x 1080, 1.25 arcmin per pixel, depth in diopters); with --photo also the 4000 x 3000
# version of it as an sRGB JPEG (0.6 arcmin per pixel). Its Python (numpy, Pillow) is
# target/bench-venv, made by bench/venv.sh.
# For each run, eye and mode it renders with the base and then with the working tree and
# prints one table row each: wall time and peak memory of the process (GNU time), the
# sidecar's seconds_psf and seconds_render and the PSFs computed, and whether the two PNGs
# have the same pixels.
set -euo pipefail
# A failing render inside $(...) must stop the script, not print a broken row.
shopt -s inherit_errexit

ROOT=$(cd "$(dirname "$0")/.." && pwd)
TARGET=$(realpath -m "${CARGO_TARGET_DIR:-$ROOT/target}")
BASE_DIR=$TARGET/compare-base
OUT=$TARGET/compare
RUNS=1
EYES=normal,keratoconus
MODES=colour,mono
PHOTO=0

usage() { sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
fail() { echo "compare_commits.sh: $1" >&2; exit 2; }
[ $# -ge 1 ] || { echo "compare_commits.sh: give the commit to compare against" >&2; usage; }
# A commit id, not a relative name: HEAD~1 would move each time the worktree is reused.
BASE=$(git -C "$ROOT" rev-parse --verify --quiet "$1^{commit}") \
    || { echo "not a commit: $1" >&2; exit 2; }
BASE_LABEL=$(git -C "$ROOT" rev-parse --short "$BASE")
shift
while [ $# -gt 0 ]; do
    case $1 in
        --runs|--eyes|--modes) [ $# -ge 2 ] || fail "$1 needs a value" ;;&
        --runs) RUNS=$2; shift 2 ;;
        --eyes) EYES=$2; shift 2 ;;
        --modes) MODES=$2; shift 2 ;;
        --photo) PHOTO=1; shift ;;
        *) fail "unknown option $1" ;;
    esac
done
# shellcheck source=bench/check_args.sh
. "$ROOT/bench/check_args.sh"
[ -x /usr/bin/time ] || { echo "needs GNU time at /usr/bin/time" >&2; exit 2; }

echo "== building $BASE in $BASE_DIR/src and the working tree (release)"
# A worktree whose folder was deleted (cargo clean) is still registered until pruned.
git -C "$ROOT" worktree prune
if [ ! -d "$BASE_DIR/src" ]; then
    git -C "$ROOT" worktree add --detach "$BASE_DIR/src" "$BASE" >/dev/null
else
    git -C "$BASE_DIR/src" checkout --quiet --detach "$BASE"
fi
(cd "$BASE_DIR/src" && CARGO_TARGET_DIR=$BASE_DIR/target cargo build --release --quiet --bin vsi)
(cd "$ROOT" && cargo build --release --quiet --bin vsi \
    && cargo build --release --quiet -p vsi-render --example render_figures)
# shellcheck source=bench/venv.sh
. "$ROOT/bench/venv.sh"
OLD=$BASE_DIR/target/release/vsi
NEW=$TARGET/release/vsi

mkdir -p "$OUT/hd" "$OUT/photo"
"$TARGET/release/examples/render_figures" write 1920 1080 "$OUT/hd" >/dev/null
if [ "$PHOTO" = 1 ]; then
    "$TARGET/release/examples/render_figures" write 4000 3000 "$OUT/photo" >/dev/null
    "$PY" - "$OUT/photo" <<'PY'
import sys
import numpy as np
from PIL import Image
d = sys.argv[1]
a = np.clip(np.load(f"{d}/ground.npy"), 0.0, 1.0)
s = np.where(a <= 0.0031308, 12.92 * a, 1.055 * a ** (1 / 2.4) - 0.055)
Image.fromarray((s * 255 + 0.5).astype(np.uint8)).save(f"{d}/photo.jpg", quality=92)
PY
fi

# One render: tag, binary, folder, image, eye, mode flags, arcmin per pixel.
render() {
    local tag=$1 bin=$2 dir=$3 img=$4 eye=$5 mode=$6 arcmin=$7
    local out=$dir/$tag-$eye${mode// /}
    # shellcheck disable=SC2086
    if ! /usr/bin/time -f "%e %M" -o "$out.time" "$bin" render "$eye" $mode \
        --image "$dir/$img" --depth "$dir/ground-depth.npy" --depth-unit diopters \
        --arcmin-per-px "$arcmin" -o "$out.png" >/dev/null 2>"$out.err"; then
        echo "$bin render $eye $mode failed:" >&2
        cat "$out.err" >&2
        return 1
    fi
    echo "$out"
}
row() {
    "$PY" - "$@" <<'PY'
import json, sys
out, tag, label, other = sys.argv[1:]
wall, kb = open(out + ".time").read().split()
e = json.load(open(out + ".json"))["eyes"][0]
same = ""
if other:
    import numpy as np
    from PIL import Image
    a = np.asarray(Image.open(other + ".png"))
    b = np.asarray(Image.open(out + ".png"))
    same = "same pixels" if a.shape == b.shape and (a == b).all() else "pixels differ"
print(f"| {label} | {tag} | {float(wall):.2f} s | {e['seconds_psf']:.2f} s | "
      f"{e['seconds_render']:.2f} s | {e['psfs_computed']} | {int(kb) / 1024:.0f} MB | {same} |")
PY
}

echo "| case | build | wall | PSFs | layers | PSFs computed | peak memory | pixels |"
echo "|---|---|---|---|---|---|---|---|"
for run in $(seq 1 "$RUNS"); do
    for eye in ${EYES//,/ }; do
        for mode in ${MODES//,/ }; do
            case $mode in
                colour) flags="" ;;
                mono) flags="--mono" ;;
                *) fail "unknown mode $mode" ;;
            esac
            label="1920 x 1080, $eye, $mode"
            a=$(render base "$OLD" "$OUT/hd" ground.npy "$eye" "$flags" 1.25)
            row "$a" "$BASE_LABEL" "$label" ""
            b=$(render new "$NEW" "$OUT/hd" ground.npy "$eye" "$flags" 1.25)
            row "$b" "working tree" "$label" "$a"
        done
    done
    if [ "$PHOTO" = 1 ]; then
        label="4000 x 3000 JPEG, keratoconus, colour"
        a=$(render base "$OLD" "$OUT/photo" photo.jpg keratoconus "" 0.6)
        row "$a" "$BASE_LABEL" "$label" ""
        b=$(render new "$NEW" "$OUT/photo" photo.jpg keratoconus "" 0.6)
        row "$b" "working tree" "$label" "$a"
    fi
done
