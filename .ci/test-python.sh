#!/usr/bin/env bash
# The Python package's pytest suite (python/tests): a virtual environment in target/pyvenv
# (created once, reused), the test dependencies (maturin to build; numpy; pytest;
# colour-science + OpenImageIO + Pillow as independent peers for the interop and file checks),
# the package built and installed by `maturin develop --release`, then pytest. Needs
# the `specgraph` CLI binary (built by the README's `cargo test --workspace --release`, rebuilt
# here if missing) for the CLI-equality tests. The `s3://` cache test (tests/test_cache.py)
# needs the S3 server of .ci/setup-cluster.sh, which .ci/run sources before it runs this
# suite (its SPECGRAPH_TEST_S3_* variables are inherited); alone: `CI=true bash -c 'source
# .ci/lib.sh; source .ci/setup-cluster.sh; bash .ci/test-python.sh'`.
set -euo pipefail
cd "$(dirname "$0")/.."
source .ci/lib.sh
t0=$(date +%s)
VENV="$PWD/target/pyvenv"
PY="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
    echo "ci: python venv $VENV"
    ci_quiet "$PY" -m venv "$VENV"
fi
# Bump the stamp's suffix when the list changes.
STAMP="$VENV/.specgraph-test-deps-1"
if [ ! -e "$STAMP" ]; then
    echo "ci: pip install the Python test dependencies"
    ci_quiet "$VENV/bin/python" -m pip install --quiet --upgrade pip
    ci_quiet "$VENV/bin/python" -m pip install --quiet "maturin>=1.9.4,<2" numpy pytest \
        colour-science openimageio pillow
    touch "$STAMP"
fi
[ -x target/release/specgraph ] || ci_quiet cargo build --release -p specgraph-cli --features remote
# Build the extension in the workspace target/ and install it into the venv (editable).
ci_quiet env VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" \
    "$VENV/bin/maturin" develop --release --features remote --manifest-path python/Cargo.toml
export SPECGRAPH_CLI="$PWD/target/release/specgraph"
set +e
"$VENV/bin/python" -m pytest python/tests -q -p no:cacheprovider
rc=$?
set -e
echo "ci: python tests took $(( $(date +%s) - t0 )) s"
# pytest's 5 means no test was collected: a broken suite, not a pass.
if [ "$rc" -eq 5 ]; then
    echo "ci: pytest collected no tests" >&2
    exit 1
fi
exit "$rc"
