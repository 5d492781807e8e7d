#!/usr/bin/env bash
# Issue 22's build figure: how long a fresh clone of this repository takes to build the README's
# main job (`cargo build --release -p specgraph-cli`) and `pip install ./python` on this machine.
#
# It times compilation, not downloads: `cargo fetch` fills CARGO_HOME (untimed) and the builds
# run `--offline`; maturin is installed into the venv first and pip runs without build
# isolation, so pip downloads nothing while timed. Each build starts from an empty target
# folder of its own (a user who runs both commands shares one, and the second is then faster).
# Run it on an idle machine: `bash bench/fresh-build.sh [COMMIT]` (default HEAD).
set -euo pipefail
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
rev=${1:-HEAD}
work=$(mktemp -d "${TMPDIR:-/tmp}/specgraph-fresh-build.XXXXXX")
trap 'rm -rf "$work"' EXIT
git clone -q --no-checkout "$repo" "$work/src"
git -C "$work/src" checkout -q "$(git -C "$repo" rev-parse "$rev")"
cd "$work/src"
echo "fresh-build: $(git log -1 --format='%h %s' | cut -c1-72)"
echo "fresh-build: $(nproc) cores, cargo $(cargo --version | cut -d' ' -f2)"
cargo fetch --locked -q
python3 -m venv "$work/venv"
"$work/venv/bin/python" -m pip install -q --disable-pip-version-check "maturin>=1.9.4,<2"

ratio() { echo "scale=2; $1 / $2" | bc; }
t0=$(date +%s.%N)
CARGO_TARGET_DIR="$work/target-cli" cargo build -q --release --locked --offline -p specgraph-cli
t1=$(date +%s.%N)
cli=$(echo "$t1 - $t0" | bc)
printf 'main job build (cargo build --release -p specgraph-cli): %6.1f s = %s × the 4 min bound (goal 3 min: %s ×)\n' \
    "$cli" "$(ratio "$cli" 240)" "$(ratio "$cli" 180)"
t1=$(date +%s.%N)
# pip runs the venv's maturin (no build isolation), so the venv's bin/ comes first.
PATH="$work/venv/bin:$PATH" CARGO_TARGET_DIR="$work/target-py" CARGO_NET_OFFLINE=true \
    "$work/venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation ./python
t2=$(date +%s.%N)
py=$(echo "$t2 - $t1" | bc)
"$work/venv/bin/python" -c 'import specgraph' # the wheel installed is importable
printf 'pip install ./python:                                   %6.1f s = %s × the 5 min bound\n' \
    "$py" "$(ratio "$py" 300)"
