#!/bin/bash
# A tsm-testbed sweep as a Slurm job array: one array task per shard, then
# one merge job once every task has succeeded (docs/cluster.md).
#
#   mkdir -p out/sweep    # Slurm opens the --output log below before the script runs
#   sbatch --array=0-31 docs/cluster/sweep_array.sbatch sweeps/default_mass.toml 32
#   sbatch --dependency=afterok:<array job id> --wrap \
#     "tsm-testbed sweep sweeps/default_mass.toml --merge out/sweep/shards/default_mass.shard*of32.csv"
#
# N, the number of shards, is the second argument, not SLURM_ARRAY_TASK_COUNT:
# re-running one failed task K with `sbatch --array=K … SPEC 32` makes an
# array of one task, which must still run shard K/32.
#
# Run from the repository root on a filesystem every node shares (the spec's
# scenario and URDF paths are relative to it, and the merge reads every
# shard's CSV). `tsm-testbed` is the release binary (`cargo build --release`)
# on PATH. A task that is killed or requeued resumes its own CSV (--resume
# keeps the finished rows and re-runs only the missing cases), so a retry
# never repeats or loses a case.
#SBATCH --job-name=tsm-sweep
#SBATCH --cpus-per-task=2
#SBATCH --mem=1G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=out/sweep/slurm-%A_%a.log

set -euo pipefail
SPEC="${1:?usage: sbatch --array=0-(N-1) sweep_array.sbatch SPEC.toml N}"
N="${2:?usage: sbatch --array=0-(N-1) sweep_array.sbatch SPEC.toml N (the number of shards)}"
I="${SLURM_ARRAY_TASK_ID:?run as a job array: sbatch --array=0-(N-1)}"
NAME="$(basename "$SPEC" .toml)"
mkdir -p out/sweep/shards
# --shard I/N: the cases with index % N == I; each case's inputs depend only
# on (seed, index), so the shards are the single sweep's cases, split.
exec tsm-testbed sweep "$SPEC" \
  --shard "$I/$N" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --resume \
  --out "out/sweep/shards/$NAME.shard${I}of${N}.csv" \
  --quiet
