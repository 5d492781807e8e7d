"""Zero copy (issue 13, must-show 3): an output array is a view of the engine's buffer (same
address), and handing a 4096×2048×6 float32 output (192 MiB) to numpy costs no second copy in
peak memory. Peak RSS is measured from /proc (VmHWM, reset through /proc/self/clear_refs), in a
fresh interpreter so nothing else in the test session moves it; the same measurement on
`numpy.array(view)` (a real copy) shows the measure can see a copy."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import specgraph
from conftest import project

CHILD = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    import specgraph

    def kib(field):
        for line in open("/proc/self/status"):
            if line.startswith(field + ":"):
                return int(line.split()[1])
        raise RuntimeError(field)

    def reset_peak():
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")

    @specgraph.node(type="py_ramp", outputs={"out": "Image"}, params={"width": 16, "height": 8})
    def py_ramp(width, height):
        x = (np.arange(width * height * 6, dtype=np.int64) % 1021).astype(np.float32)
        return specgraph.Image(x.reshape(height, width, 6), channels=[f"b{i}" for i in range(6)])

    g = specgraph.load(sys.argv[1])
    r = g.run(threads=2)
    out = {}
    reset_peak()
    before = kib("VmRSS")
    a = r["ramp"]
    total = float(np.asarray(a, dtype=np.float32).sum(dtype=np.float64))
    out["view_peak_kib"] = kib("VmHWM") - before
    out["same_address"] = a.__array_interface__["data"][0] == r.buffer_address("ramp")
    out["shape"] = list(a.shape)
    out["sum"] = total
    out["probe"] = [float(a[2047, 4095, 5]), float(a[1, 2, 3])]
    reset_peak()
    before = kib("VmRSS")
    c = np.array(a)
    c.sum()
    out["copy_peak_kib"] = kib("VmHWM") - before
    print(json.dumps(out))
    """
)


def test_a_4096x2048x6_output_costs_no_second_copy(tmp_path):
    if not Path("/proc/self/clear_refs").exists():
        pytest.skip("LOUD SKIP: no /proc/self/clear_refs to reset the peak RSS on this system")
    graph = project(tmp_path, "big.ron")
    proc = subprocess.run([sys.executable, "-c", CHILD, str(graph)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    m = json.loads(proc.stdout.strip().splitlines()[-1])
    buffer_kib = 4096 * 2048 * 6 * 4 // 1024
    assert m["shape"] == [2048, 4096, 6]
    assert m["same_address"]
    # Values through the view are the node's: i mod 1021 at flat index i = (y·4096 + x)·6 + c.
    assert m["probe"] == [((2047 * 4096 + 4095) * 6 + 5) % 1021, ((1 * 4096 + 2) * 6 + 3) % 1021]
    flat = np.arange(4096 * 2048 * 6, dtype=np.int64) % 1021
    assert m["sum"] == float(flat.sum())
    # The view: no new pixels (a few MiB of interpreter noise at most).
    assert m["view_peak_kib"] < 0.05 * buffer_kib, m
    # The control: a copy does show up as one more buffer.
    assert m["copy_peak_kib"] > 0.9 * buffer_kib, m


def test_slices_and_arrays_keep_the_buffer_alive(tmp_path):
    @specgraph.node(type="py_small", outputs={"out": "Image"}, params={"level": 1.5})
    def py_small(level):
        return specgraph.Image(np.full((4, 5, 3), level, dtype=np.float32), camera="nikon_d5100")

    p = tmp_path / "small.ron"
    p.write_text('(nodes: [(id: "s", type: "py_small", params: (level: 2.5))])')
    r = specgraph.load(p).run()
    a = r["s"]
    addr = r.buffer_address("s")
    part = a[1:3, :, 0]
    del a, r
    import gc

    gc.collect()
    # The slice still reads the engine's values (its base chain holds the engine's Arc).
    assert np.all(np.asarray(part) == 2.5)
    assert part.__array_interface__["data"][0] >= addr
    assert part.base is not None


def test_an_image_with_a_pending_map_is_materialised(tmp_path):
    """`wiener_estimate` on an image composes a pending map (no pixels); its value is the map
    applied, which equals applying the Wiener matrix by hand in numpy."""

    @specgraph.node(type="py_rgb", outputs={"out": "Image"})
    def py_rgb():
        rng = np.random.default_rng(3)
        return specgraph.Image(rng.uniform(0.1, 0.9, (6, 8, 3)).astype(np.float32), camera="nikon_d5100")

    p = tmp_path / "est.ron"
    p.write_text(
        """(nodes: [
            (id: "rgb", type: "py_rgb"),
            (id: "camera", type: "sensitivity", params: (camera: "builtin:nikon_d5100")),
            (id: "light", type: "illuminant", params: (spec: "D65")),
            (id: "training", type: "spectra", params: (source: "builtin:ces99")),
            (id: "w", type: "wiener_matrix", inputs: {"sensitivity": "camera", "illuminant": "light", "training": "training"}),
            (id: "est", type: "wiener_estimate", inputs: {"image": "rgb", "matrix": "w"}),
        ])"""
    )
    r = specgraph.load(p).run()
    est, w, rgb = r["est"], r["w"], r["rgb"]
    assert est.shape == (6, 8, 81)
    np.testing.assert_array_equal(est.wavelengths, np.arange(380, 781, 5))
    by_hand = np.einsum("lc,hwc->hwl", np.asarray(w), np.asarray(rgb, dtype=np.float64))
    np.testing.assert_allclose(np.asarray(est), by_hand, rtol=1e-4, atol=1e-5)
