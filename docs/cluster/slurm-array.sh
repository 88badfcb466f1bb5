#!/usr/bin/env bash
# A long clip seen by one eye, as a Slurm job array: task I of N renders every frame whose
# number modulo N is I into its own folder, and a last job, run after the array, encodes the
# union as one MP4. The frames of each task are byte for byte those of an unsharded run.
#
#   sbatch docs/cluster/slurm-array.sh              # the array (N = 16 tasks)
#   sbatch --dependency=afterok:<array job id> --wrap \
#     "vsi video join 'parts/part-*/%04d.png' --fps 30 -o seen.mp4"
#
#SBATCH --job-name=vsi-video
#SBATCH --array=0-15
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --time=02:00:00
#SBATCH --output=logs/vsi-video-%A-%a.out
set -euo pipefail

N=16
I=${SLURM_ARRAY_TASK_ID:?run this script with sbatch --array}
EYE=${EYE:-keratoconus}
mkdir -p parts logs
# rayon, the thread pool vsi renders with, takes as many threads as it is given cores.
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-4}
vsi video "$EYE" \
    --frames 'clip/%04d.png' --depth-frames 'depth/%04d.exr' \
    --fov-deg 60 --fps 30 --quiet \
    --shard "$I/$N" -o "parts/part-$I/%04d.png"
