"""graphs/paper.ron from Python against the CLI (issue 13, must-show 1), at the toy size of
tests/paper.rs: the arrays a run hands back are bit for bit the pixels of the EXR and PNG the
CLI writes for the same graph and overrides (read back with OpenImageIO and Pillow, not with
specgraph's own readers), a change of illuminant re-runs Step B only, and `relight` equals
`specgraph relight`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import specgraph
from conftest import project, run_cli, set_args

TOY = {
    "trace.width": 48,
    "trace.height": 27,
    "trace.spp": 4,
    "capture.width": 128,
    "capture.height": 64,
    "merge.white": "Patch(x: 0, y: 31, width: 3, height: 3, reflectance: 0.8866)",
    "display.y_white": 120,
}

# Everything the render depends on; none of it depends on `illuminant` (tests/paper.rs).
STEP_A = [
    "capture", "merge", "camera", "capture_light", "training", "capture_wiener", "background",
    "virtual", "virtual_wiener", "env", "chart", "paint", "paint_spectra", "trace", "bands", "reconstruct",
]
STEP_B = ["illuminant", "relit", "xyz", "display", "output", "paint_measured", "paint_rendered", "plot"]


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    graph = project(root, "paper.ron")
    run_cli(root, ["run", str(graph), "--no-cache", *set_args(TOY)])
    return root


@pytest.fixture(scope="module")
def py_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("py")
    g = specgraph.load(project(root, "paper.ron"))
    for k, v in TOY.items():
        g.set(k, v)
    return g, g.run()


def read_exr_oiio(path: Path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    pixels = inp.read_image(0, 0, 0, spec.nchannels, "float")
    names = list(spec.channelnames)
    inp.close()
    return names, np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)


def read_png(path: Path) -> np.ndarray:
    from PIL import Image as PILImage

    with PILImage.open(path) as im:
        return np.asarray(im.convert("RGB"))


def test_arrays_equal_the_cli_files_bit_for_bit(cli_run, py_run):
    _, r = py_run
    trace = r["trace"]
    assert isinstance(trace, specgraph.Image)
    assert trace.shape == (27, 48, 6) and trace.dtype == np.float32
    # The virtual camera of paper.ron is `gaussian:6:420-670:50`: six bands centred 50 nm apart.
    np.testing.assert_array_equal(trace.wavelengths, [420, 470, 520, 570, 620, 670])
    names, exr = read_exr_oiio(cli_run / "out" / "paper_bands.exr")
    assert names == trace.channels
    assert np.array_equal(np.asarray(trace).view(np.uint32), exr.view(np.uint32))

    display = r["display"]
    png = read_png(cli_run / "out" / "paper.png")
    assert display.dtype == np.uint8 and display.shape == png.shape == (27, 48, 3)
    assert np.array_equal(np.asarray(display), png)
    assert int(png.std()) > 0, "a blank picture would make the comparison meaningless"


def test_outputs_are_views_of_the_engine_buffer(py_run):
    _, r = py_run
    trace = r["trace"]
    assert trace.__array_interface__["data"][0] == r.buffer_address("trace")
    assert not trace.flags.writeable, "the engine's cached buffer must not be writeable"
    with pytest.raises(ValueError):
        trace[0, 0, 0] = 1.0
    # `"node"` is `"node.<first output>"`.
    assert r["trace.image"].__array_interface__["data"][0] == r.buffer_address("trace")


def test_a_second_run_after_a_new_illuminant_reruns_step_b_only(py_run):
    g, first = py_run
    # `capture_light` and `illuminant` are both D65: whichever runs second may hit the first's
    # cache entry within the same run, so the first run is "computed" or "cached", never failed.
    assert {s["status"] for s in first.stats} <= {"computed", "cached"}
    assert set(s["id"] for s in first.stats) == set(STEP_A + STEP_B)
    g.set("illuminant.spec", "A")
    second = g.run()
    status = {s["id"]: s["status"] for s in second.stats}
    assert all(status[n] == "cached" for n in STEP_A), status
    assert all(status[n] == "computed" for n in STEP_B), status
    # Tungsten A against D65: the picture changes, the render does not.
    assert not np.array_equal(second["display"], first["display"])
    assert np.array_equal(second["trace"], first["trace"])
    for rec in second.stats:
        assert set(rec) == {"id", "type", "status", "ms", "bytes"}
    g.set("illuminant.spec", "D65")


def test_relight_equals_the_cli_relight(cli_run, tmp_path):
    exr = cli_run / "out" / "paper_bands.exr"
    png = tmp_path / "f11.png"
    run_cli(tmp_path, ["relight", str(exr), "--illuminant", "F11", "--y-white", "150", "-o", str(png)])
    relit = specgraph.relight(exr, illuminant="F11", y_white=150)
    assert relit.dtype == np.uint8
    assert np.array_equal(np.asarray(relit), read_png(png))
    # An N-band image in memory with its Wiener matrix gives the same pixels as the file.
    bands = specgraph.read_exr(exr)
    assert np.array_equal(np.asarray(specgraph.relight(bands, illuminant="F11", y_white=150)), np.asarray(relit))
