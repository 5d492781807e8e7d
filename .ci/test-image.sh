#!/usr/bin/env bash
# The container image of deploy/kubernetes/ (deploy/build-image.sh: FROM scratch, nothing
# pulled from an image registry), built from target/release/specgraph and run with podman:
# `specgraph --version` inside it; an https S3 endpoint is tried (the CA bundle loads); shard 0/2 of a small graphs/paper.ron inside and outside it,
# each with its own cache folder (the container's mounted at /cache), must leave the same cache
# entries, byte for byte; then shard 1/2 and `--assemble` inside (out/ mounted) must write the
# bytes of a plain run outside; with the S3 bucket of .ci/setup-cluster.sh (always in CI), both
# shards in containers on the bucket, assembled outside from it alone, give those bytes too.
#
# Running a container here: podman's default runtime crun (1.8) refuses this kind of machine's
# hybrid cgroups ("cgroups in hybrid mode not supported": cgroup v1 controllers plus hugetlb on
# the cgroup2 mount), so runc runs the containers; and podman's default rlimits (nofile and
# nproc raised to their maximum) are refused (no CAP_SYS_RESOURCE), as is `--ulimit host`, so
# both are given explicitly: nofile at the hard limit, nproc at the hard limit but at most
# kernel.pid_max (above it the runtime's setrlimit fails here).
set -euo pipefail
cd "$(dirname "$0")/.."
source .ci/lib.sh
t0=$(date +%s)
ci_apt podman runc ca-certificates binutils
[ -x target/release/specgraph ] || ci_quiet cargo build --release -p specgraph-cli --features remote
bin="$PWD/target/release/specgraph"
tag="localhost/specgraph:ci-$$"
ci_on_exit "podman rmi -f '$tag' >/dev/null 2>&1"
deploy/build-image.sh "$tag" >/dev/null
t1=$(date +%s)

nofile=$(ulimit -Hn)
[ "$nofile" = unlimited ] && nofile=1048576
nproc=$(ulimit -Hu)
pid_max=$(cat /proc/sys/kernel/pid_max)
if [ "$nproc" = unlimited ] || [ "$nproc" -gt "$pid_max" ]; then nproc=$pid_max; fi
ctr() {
    podman --runtime runc run --rm --network none \
        --ulimit "nofile=$nofile:$nofile" --ulimit "nproc=$nproc:$nproc" "$@"
}

want=$("$bin" --version)
got=$(ctr "$tag" specgraph --version)
[ "$got" = "$want" ] || { echo "image: --version says '$got', the binary '$want'" >&2; exit 1; }

# The image's CA bundle: without one, the S3 client (rustls, native roots) cannot even be built
# for an https endpoint ("cannot configure the S3 client"); with it, the request is made and
# refused (nothing listens on port 9 in the container's own network namespace).
r=$(ctr -e AWS_ENDPOINT_URL=https://127.0.0.1:9 -e AWS_REGION=us-east-1 -e AWS_ACCESS_KEY_ID=x \
    -e AWS_SECRET_ACCESS_KEY=y "$tag" specgraph run graphs/paper.ron --cache s3://specgraph/x \
    2>&1 || true)
case "$r" in
*"cannot reach https://127.0.0.1:9"*) ;;
*) echo "image: an https S3 endpoint is not reached from inside the image: $r" >&2; exit 1 ;;
esac

# paper.ron at a test size: 32 rows are 2 tile rows, so 2 shards.
small=(--set trace.width=64 --set trace.height=32 --set trace.spp=2
    --set capture.width=128 --set capture.height=64
    --set "merge.white=Patch(x: 0, y: 31, width: 3, height: 3, reflectance: 0.8866)")
work=$(mktemp -d /tmp/specgraph-image-test.XXXXXX)
ci_on_exit "rm -rf '$work'"
mkdir -p "$work/host/graphs" "$work/cache-host" "$work/cache-ctr" "$work/out-ctr"
cp graphs/paper.ron "$work/host/graphs/"

(cd "$work/host" && ci_quiet "$bin" run graphs/paper.ron "${small[@]}" --shard 0/2 \
    --cache "$work/cache-host")
ci_quiet ctr -v "$work/cache-ctr:/cache" "$tag" \
    specgraph run graphs/paper.ron "${small[@]}" --shard 0/2 --cache /cache
n=$(find "$work/cache-host/v3" -name '*.entry' | wc -l)
[ "$n" -gt 0 ] || { echo "image: the shard outside left no cache entry" >&2; exit 1; }
if ! diff -r -x tmp -x size "$work/cache-host/v3" "$work/cache-ctr/v3" >&2; then
    echo "image: shard 0/2 inside the container left other cache entries than outside" >&2
    exit 1
fi

ci_quiet ctr -v "$work/cache-ctr:/cache" "$tag" \
    specgraph run graphs/paper.ron "${small[@]}" --shard 1/2 --cache /cache
ci_quiet ctr -v "$work/cache-ctr:/cache" -v "$work/out-ctr:/project/out" "$tag" \
    specgraph run graphs/paper.ron "${small[@]}" --assemble --cache /cache
(cd "$work/host" && ci_quiet "$bin" run graphs/paper.ron "${small[@]}" --no-cache)
for f in paper.png paper_bands.exr paper_chromaticity.png; do
    if ! cmp "$work/host/out/$f" "$work/out-ctr/$f"; then
        echo "image: out/$f assembled in the container differs from a plain run outside" >&2
        exit 1
    fi
done
# The Kubernetes recipe's way: both shards in containers on the S3 bucket of
# .ci/setup-cluster.sh (host network, to reach it on 127.0.0.1), assembled outside from the
# bucket alone, computing nothing: a plain run's bytes.
s3="no S3 bucket"
if [ -n "${SPECGRAPH_TEST_S3_ENDPOINT:-}" ]; then
    url="s3://$SPECGRAPH_TEST_S3_BUCKET/image-test-$$-$(date +%s)"
    aws=(AWS_ENDPOINT_URL="$SPECGRAPH_TEST_S3_ENDPOINT" AWS_REGION="$SPECGRAPH_TEST_S3_REGION"
        AWS_ACCESS_KEY_ID="$SPECGRAPH_TEST_S3_KEY_ID"
        AWS_SECRET_ACCESS_KEY="$SPECGRAPH_TEST_S3_SECRET")
    for i in 0 1; do
        ci_quiet podman --runtime runc run --rm --network host \
            --ulimit "nofile=$nofile:$nofile" --ulimit "nproc=$nproc:$nproc" \
            "${aws[@]/#/--env=}" "$tag" specgraph run graphs/paper.ron "${small[@]}" \
            --shard "$i/2" --cache "$url" --local-cache /tmp/cache
    done
    mkdir -p "$work/s3/graphs"
    cp graphs/paper.ron "$work/s3/graphs/"
    log=$(cd "$work/s3" && env -u AWS_PROFILE "${aws[@]}" "$bin" run graphs/paper.ron \
        "${small[@]}" --assemble --cache "$url" --local-cache "$work/s3/local" 2>&1) || {
        echo "image: assembling the containers' shards from $url failed: $log" >&2
        exit 1
    }
    case "$log" in
    *"assembled from 2 shards: 2 from the cache, 0 computed"*) ;;
    *) echo "image: the assemble did not find both shards in $url: $log" >&2; exit 1 ;;
    esac
    for f in paper.png paper_bands.exr paper_chromaticity.png; do
        cmp "$work/host/out/$f" "$work/s3/out/$f" || {
            echo "image: out/$f assembled from the containers' shards in $url differs" >&2
            exit 1
        }
    done
    env "${aws[@]}" "$bin" cache clear --cache "$url" >/dev/null 2>&1 || true
    s3="both shards on $url, assembled outside = a plain run"
elif [ "${CI:-}" = true ]; then
    echo "image: CI=true but no S3 bucket (SPECGRAPH_TEST_S3_* unset: .ci/setup-cluster.sh)" >&2
    exit 1
else
    echo "!!!!!!!! image: the S3 check SKIPPED (no SPECGRAPH_TEST_S3_*; source .ci/lib.sh; source .ci/setup-cluster.sh) !!!!!!!!" >&2
fi

echo "image: $tag: --version, https client, shard 0/2 ($n cache entries, the same bytes inside and outside)," \
    "shard 1/2 + assemble inside = a plain run outside (3 files), $s3; build $((t1 - t0)) s," \
    "runs $(($(date +%s) - t1)) s"
