#!/bin/bash
# A Slurm array job rendering the shots of one scene as separate tasks that bake Step I once
# (issue 17; docs/cluster.md): every task points `pbgi render --cache-dir` at one folder on the
# shared filesystem. The first task to reach a cloud bakes it under a lock file; the others wait
# for the lock and read the file, so 64 tasks bake once and gather 64 times.
#   sbatch --array=0-63 deploy/cluster/slurm-shots.sbatch scenes/street.glb /mnt/pbgi/renders
#SBATCH --job-name=pbgi-shots
#SBATCH --cpus-per-task=8
#SBATCH --mem=8G
#SBATCH --time=01:00:00
#SBATCH --output=%x-%A_%a.log
set -euo pipefail
scene=$1
out=$2
mkdir -p "$out" /mnt/pbgi/clouds
# Shot N is camera N of the scene; a shot list file would map the index to camera and frame.
exec pbgi render "$scene" --camera "$SLURM_ARRAY_TASK_ID" --threads "$SLURM_CPUS_PER_TASK" \
    --preset final --width 1920 --height 1080 \
    --cache-dir /mnt/pbgi/clouds \
    --stats "$out/shot-$SLURM_ARRAY_TASK_ID.json" \
    -o "$out/shot-$SLURM_ARRAY_TASK_ID.exr" --progress none
