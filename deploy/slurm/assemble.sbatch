#!/bin/bash
# Assemble: joins the shards in the shared cache (computing none; a missing shard is an error
# naming it) and runs the rest of the graph, writing its outputs (out/paper.png, …).
# Submitted by submit.sh with --dependency=afterok on the shard array.
#SBATCH --job-name=specgraph-assemble
#SBATCH --cpus-per-task=1
#SBATCH --output=specgraph-assemble-%j.out
set -euo pipefail
cd "${SPECGRAPH_WORKDIR:-$SLURM_SUBMIT_DIR}"
local_cache="${SPECGRAPH_LOCAL_CACHE:-${TMPDIR:-/tmp}/specgraph-cache}"
# shellcheck disable=SC2086
exec "${SPECGRAPH:-specgraph}" run "${SPECGRAPH_GRAPH:-graphs/paper.ron}" --assemble \
    --cache "$SPECGRAPH_CACHE" --local-cache "$local_cache" ${SPECGRAPH_ARGS:-}
