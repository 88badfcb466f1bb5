#!/usr/bin/env bash
# vsi against the numpy baseline of the same steps, measured in one run on the same inputs.
#
#   bench/run_numpy_baseline.sh [--eyes normal,keratoconus] [--modes colour,mono] [--mono]
#                               [--size 1920x1080] [--runs N] [--out DIR] [--whole-frame]
#
# For each run, eye and mode (colour is vsi's default; --mono is --modes mono): times
# `vsi render` end to end (its wall clock, PSFs, reading and writing the PNG included), renders
# once more to linear .npy for the comparison, then times the numpy baseline's layered part
# (bench/numpy_layered.py; its PSFs come from `vsi psf` and are not timed), and prints a table
# of the seconds, the ratio and the PSNR between the two linear outputs.
#
# Python is needed only here: the script installs bench/requirements.txt into
# target/bench-venv. vsi itself is built with cargo (CARGO_TARGET_DIR is honoured).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
VSI=$TARGET/release/vsi
FIGURES=$TARGET/release/examples/render_figures

# The ground-plane scene of docs/benchmarks.md and the sampling render_figures writes it at.
SIZE=1920x1080
ARCMIN_PER_PX=1.25
EYES=normal
MODES=colour
RUNS=1
OUT=$ROOT/target/bench-numpy
WHOLE_FRAME=()

usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
fail() { echo "run_numpy_baseline.sh: $1" >&2; exit 2; }
while [ $# -gt 0 ]; do
    case $1 in
        --eyes|--modes|--size|--runs|--out)
            [ $# -ge 2 ] || fail "$1 needs a value" ;;&
        --eyes) EYES=$2; shift 2 ;;
        --modes) MODES=$2; shift 2 ;;
        --mono) MODES=mono; shift ;;
        --size) SIZE=$2; shift 2 ;;
        --runs) RUNS=$2; shift 2 ;;
        --out) OUT=$2; shift 2 ;;
        --whole-frame) WHOLE_FRAME=(--whole-frame); shift ;;
        -h|--help) usage ;;
        *) echo "run_numpy_baseline.sh: unknown option $1" >&2; usage ;;
    esac
done
# Every value is checked before the build, so a typo costs nothing.
# shellcheck source=bench/check_args.sh
. "$ROOT/bench/check_args.sh"
[[ $SIZE =~ ^[1-9][0-9]*x[1-9][0-9]*$ ]] || fail "--size must be WIDTHxHEIGHT, e.g. 1920x1080, got '$SIZE'"
WIDTH=${SIZE%x*}
HEIGHT=${SIZE#*x}

echo "== building vsi and the scene writer (release)"
(cd "$ROOT" && cargo build --release --quiet --bin vsi \
    && cargo build --release --quiet -p vsi-render --example render_figures)

# shellcheck source=bench/venv.sh
. "$ROOT/bench/venv.sh"
echo "== python: $VENV"

mkdir -p "$OUT"
SCENE=$OUT/scene-$SIZE
mkdir -p "$SCENE"
echo "== scene: $SCENE"
"$FIGURES" write "$WIDTH" "$HEIGHT" "$SCENE"

now() { date +%s.%N; }
minus() { awk "BEGIN { printf \"%.3f\", $1 - $2 }"; }
ROWS=()
for run in $(seq 1 "$RUNS"); do
    for eye in ${EYES//,/ }; do
        for mode in ${MODES//,/ }; do
            case $mode in
                colour) MODE_FLAGS=() ;;
                mono) MODE_FLAGS=(--mono) ;;
                *) echo "unknown mode $mode (colour or mono)" >&2; exit 2 ;;
            esac
            tag=$OUT/$eye-$mode-run$run
            render=("$VSI" render "$eye" "${MODE_FLAGS[@]}" --image "$SCENE/ground.npy"
                --depth "$SCENE/ground-depth.npy" --depth-unit diopters
                --arcmin-per-px "$ARCMIN_PER_PX" --quiet)
            echo "== run $run: $eye, $mode"
            # The timed render writes a PNG, as a user would; its sidecar has the plan.
            t0=$(now); "${render[@]}" -o "$tag.png"; t1=$(now)
            # The same render to linear float for the PSNR (timed too, but not in the ratio).
            "${render[@]}" -o "$tag-linear.npy"; t2=$(now)
            echo "{\"wall_png\": $(minus "$t1" "$t0"), \"wall_npy\": $(minus "$t2" "$t1")}" \
                >"$tag-wall.json"
            "$PY" "$ROOT/bench/numpy_layered.py" --vsi "$VSI" --eye "$eye" \
                --image "$SCENE/ground.npy" --depth "$SCENE/ground-depth.npy" \
                --sidecar "$tag.json" --psf-dir "$OUT/psfs-$eye-$mode-$SIZE" \
                --reference "$tag-linear.npy" -o "$tag-numpy.npy" --result "$tag-numpy.json" \
                "${WHOLE_FRAME[@]}" >/dev/null
            ROWS+=("$tag")
        done
    done
done

echo
echo "== $SIZE, $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
"$PY" - "${ROWS[@]}" <<'EOF'
import json, sys

def load(path):
    with open(path) as f:
        return json.load(f)

head = ("eye", "colour", "planes", "vsi wall", "vsi PSFs", "vsi layers", "numpy layers", "ratio",
        "layers ratio", "PSNR dB")
print("| " + " | ".join(head) + " |")
print("|" + "---|" * len(head))
for tag in sys.argv[1:]:
    wall = load(tag + "-wall.json")["wall_png"]
    eye = load(tag + ".json")["eyes"][0]
    numpy = load(tag + "-numpy.json")
    t = numpy["seconds_layered"]
    print(f"| {numpy['eye']} | {numpy['colour']} | {numpy['planes']} | {wall:.2f} s "
          f"| {eye['seconds_psf']:.2f} s | {eye['seconds_render']:.2f} s | {t:.2f} s "
          f"| {t / wall:.1f}x | {t / eye['seconds_render']:.1f}x | {numpy['psnr_db']:.1f} |")
print()
print("ratio: numpy's layered part (PSFs free) over vsi's whole process, PNG written;")
print("layers ratio: the same over vsi's own layer time (sidecar seconds_render).")
EOF
