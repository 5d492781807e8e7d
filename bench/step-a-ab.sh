#!/usr/bin/env bash
# Issue 25's Step A figure: `graphs/paper.ron`'s default run, the `trace` node's wall time, of
# two specgraph binaries (BEFORE and AFTER) alternated in one sitting: before, after, before,
# after … ROUNDS times (default 3), each job started only when the machine is idle (under
# MAX_BUSY percent of all CPUs busy over one second, default 5, from /proc/stat; a round that
# waited more than 10 min is dropped and counted). Prints each round's times and the median of the
# per-round ratios (after ÷ before) with their range.
#
#   bash bench/step-a-ab.sh BEFORE_BIN AFTER_BIN [ROUNDS]
#
# Both binaries run the same graph from this checkout with --no-cache -j 2, so the
# content-addressed cache never answers for either.
set -euo pipefail
before=$1
after=$2
rounds=${3:-3}
max_busy=${MAX_BUSY:-5}
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
work=$(mktemp -d "${TMPDIR:-/tmp}/specgraph-step-a.XXXXXX")
trap 'rm -rf "$work"' EXIT

# Percent of all CPUs busy over one second (user + nice + system + irq + softirq + steal).
busy() {
    local a b
    a=$(head -1 /proc/stat)
    sleep 1
    b=$(head -1 /proc/stat)
    awk -v a="$a" -v b="$b" 'BEGIN {
        split(a, x); split(b, y); tot = 0; idle = 0
        for (i = 2; i <= 9; i++) tot += y[i] - x[i]
        idle = (y[5] - x[5]) + (y[6] - x[6])
        printf "%d", (tot > 0 ? 100 * (tot - idle) / tot : 0) }'
}

wait_idle() {
    local waited=0
    while [ "$(busy)" -ge "$max_busy" ]; do
        waited=$((waited + 1))
        if [ "$waited" -ge 600 ]; then return 1; fi
    done
}

# The `trace` node's ms from a --stats-json file.
trace_ms() {
    python3 -c 'import json,sys; print(next(n["ms"] for n in json.load(open(sys.argv[1]))["nodes"] if n["id"] == "trace"))' "$1"
}

run() { # BIN OUT.json
    (cd "$repo" && "$1" run graphs/paper.ron --no-cache -j 2 --stats-json "$2" >/dev/null 2>&1)
}

echo "step-a: $(nproc) cores; before $before, after $after; $rounds rounds, started under $max_busy % busy"
ratios=()
dropped=0
for r in $(seq 1 "$rounds"); do
    if ! wait_idle; then dropped=$((dropped + 1)); continue; fi
    run "$before" "$work/b.json"
    if ! wait_idle; then dropped=$((dropped + 1)); continue; fi
    run "$after" "$work/a.json"
    b=$(trace_ms "$work/b.json")
    a=$(trace_ms "$work/a.json")
    ratio=$(python3 -c "print(f'{$a / $b:.3f}')")
    ratios+=("$ratio")
    printf 'round %d: trace before %8.1f ms, after %8.1f ms: %s ×\n' "$r" "$b" "$a" "$ratio"
done
if [ "${#ratios[@]}" -eq 0 ]; then
    echo "step-a: no round completed ($dropped dropped: the machine was never idle)" >&2
    exit 1
fi
python3 - "$dropped" "${ratios[@]}" <<'EOF'
import statistics, sys
dropped, rs = int(sys.argv[1]), [float(x) for x in sys.argv[2:]]
print(f"step-a: trace wall time after ÷ before: median {statistics.median(rs):.3f}× "
      f"(range {min(rs):.3f}–{max(rs):.3f}, {len(rs)} rounds, {dropped} dropped)")
EOF
