"""Figures for `specgraph-bench python` (bench/src/python.rs prints them against the Rust
baselines it measures in the same run). Prints one JSON line:

- run_ms: median wall time of `g.run()` on graphs/colorimetry.ron, fully cached (this graph's
  in-memory cache, after one warm run), from Python;
- handover_s / memcpy_s: handing a 1920×1080×6 float32 engine image to numpy (the zero-copy
  view, wrapped as specgraph.Image) against a memcpy of the same buffer, best of N, measured
  inside the extension so both sides use the same clock.
"""

import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import specgraph


def main() -> None:
    repo = Path(sys.argv[1])
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 50
    with tempfile.TemporaryDirectory() as tmp:
        gdir = Path(tmp) / "graphs"
        gdir.mkdir()
        shutil.copy(repo / "graphs" / "colorimetry.ron", gdir / "colorimetry.ron")
        g = specgraph.load(gdir / "colorimetry.ron")
        g.run()
        times = []
        for _ in range(reps):
            t = time.perf_counter()
            r = g.run()
            times.append((time.perf_counter() - t) * 1e3)
            assert all(s["status"] == "cached" for s in r.stats)
    view, copy = specgraph._specgraph._bench_handover(1920, 1080, 6, 30)
    print(json.dumps({"run_ms": statistics.median(times), "handover_s": view, "memcpy_s": copy}))


if __name__ == "__main__":
    main()
