#!/bin/bash
# Submit graphs/paper.ron as SPECGRAPH_SHARDS render shards (default 4) plus an assemble job
# that starts when every shard succeeded. Prints "<array job id> <assemble job id>".
#
#   export SPECGRAPH_CACHE=s3://my-bucket/specgraph AWS_ENDPOINT_URL=… AWS_ACCESS_KEY_ID=… \
#          AWS_SECRET_ACCESS_KEY=… AWS_REGION=…
#   deploy/slurm/submit.sh
#
# Optional: SPECGRAPH (the binary), SPECGRAPH_GRAPH, SPECGRAPH_WORKDIR (the project folder;
# default: where you submit from), SPECGRAPH_LOCAL_CACHE, SPECGRAPH_ARGS (e.g. --set …). The
# jobs inherit this environment (sbatch's default --export=ALL).
set -euo pipefail
: "${SPECGRAPH_CACHE:?set SPECGRAPH_CACHE to s3://bucket/prefix}"
n="${SPECGRAPH_SHARDS:-4}"
here="$(cd "$(dirname "$0")" && pwd)"
shards=$(sbatch --parsable --array="0-$((n - 1))" "$here/render.sbatch")
assemble=$(sbatch --parsable --dependency="afterok:${shards%%;*}" --kill-on-invalid-dep=yes \
    "$here/assemble.sbatch")
echo "${shards%%;*} ${assemble%%;*}"
