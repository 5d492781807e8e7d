#!/bin/bash
# One render shard of a specgraph graph: array task I of N computes tile set I of N of every
# shardable node (nband_trace) into the shared cache and writes no output file.
# Submitted by submit.sh as `sbatch --array=0-(N-1)`; `--shard auto` reads SLURM_ARRAY_TASK_ID,
# SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT.
#SBATCH --job-name=specgraph-shard
#SBATCH --cpus-per-task=1
#SBATCH --output=specgraph-shard-%A_%a.out
set -euo pipefail
cd "${SPECGRAPH_WORKDIR:-$SLURM_SUBMIT_DIR}"
# A node-local cache in front of the bucket (read-through, LRU-capped).
local_cache="${SPECGRAPH_LOCAL_CACHE:-${TMPDIR:-/tmp}/specgraph-cache}"
# shellcheck disable=SC2086 # SPECGRAPH_ARGS is a list of extra arguments
exec "${SPECGRAPH:-specgraph}" run "${SPECGRAPH_GRAPH:-graphs/paper.ron}" --shard auto \
    --cache "$SPECGRAPH_CACHE" --local-cache "$local_cache" ${SPECGRAPH_ARGS:-}
