"""Values in: a notebook's own arrays fed to graph inputs (`Graph.set("id", value)`), and the
`set` conversions. Expectations are analytic (XYZ is linear in the reflectance) or round trips
(feeding the engine's own values back gives the engine's results)."""

from __future__ import annotations

import numpy as np
import pytest

import specgraph
from conftest import project


@pytest.fixture
def colorimetry(tmp_path):
    g = specgraph.load(project(tmp_path, "colorimetry.ron"))
    return g, g.run(targets=["xyz"])


def test_a_fed_reflectance_set_drives_the_graph(colorimetry):
    g, base = colorimetry
    spectra = base["spectra"]
    half = specgraph.Samples(0.5 * np.asarray(spectra), spectra.names, wavelengths=spectra.wavelengths)
    g.set("spectra", half)
    assert g.types()["spectra"] == "value"
    r = g.run(targets=["xyz"])
    # Integration is linear in the reflectance: half the spectra, half the XYZ.
    np.testing.assert_allclose(np.asarray(r["xyz"]), 0.5 * np.asarray(base["xyz"]), rtol=1e-12)
    assert r.status("illuminant") == "cached"


def test_feeding_the_engines_own_spd_is_a_round_trip(colorimetry):
    g, base = colorimetry
    light = base["illuminant"]
    g.set("illuminant", specgraph.Spectrum(np.array(light), light.wavelengths, name="D65"))
    r = g.run(targets=["xyz"])
    np.testing.assert_array_equal(np.asarray(r["xyz"]), np.asarray(base["xyz"]))
    # A fed value is copied in, so changing the numpy array afterwards changes nothing.
    mine = np.array(light)
    g.set("illuminant", specgraph.Spectrum(mine, light.wavelengths))
    mine[:] = 0.0
    again = g.run(targets=["xyz"])
    np.testing.assert_array_equal(np.asarray(again["xyz"]), np.asarray(base["xyz"]))


def test_a_fed_rgb_image_and_non_contiguous_input(tmp_path):
    p = tmp_path / "g.ron"
    p.write_text(
        """(nodes: [
            (id: "photo", type: "load_image", params: (path: "never-read.png", camera: "nikon_d5100")),
            (id: "camera", type: "sensitivity", params: (camera: "builtin:nikon_d5100")),
            (id: "light", type: "illuminant", params: (spec: "D65")),
            (id: "training", type: "spectra", params: (source: "builtin:ces99")),
            (id: "w", type: "wiener_matrix", inputs: {"sensitivity": "camera", "illuminant": "light", "training": "training"}),
            (id: "est", type: "wiener_estimate", inputs: {"image": "photo", "matrix": "w"}),
        ])"""
    )
    g = specgraph.load(p)
    rgb = np.random.default_rng(1).uniform(0, 1, (10, 12, 3))  # float64, so it is converted
    g.set("photo", specgraph.Image(rgb[:, ::-1, :], camera="nikon_d5100"))  # not contiguous
    r = g.run()
    by_hand = np.einsum("lc,hwc->hwl", np.asarray(r["w"]), rgb[:, ::-1, :].astype(np.float32).astype(np.float64))
    np.testing.assert_allclose(np.asarray(r["est"]), by_hand, rtol=1e-4, atol=1e-5)
    assert r["photo"].dtype == np.float32


def test_set_takes_python_values_or_ron_text_and_refuses_bad_ones(tmp_path):
    g = specgraph.load(project(tmp_path, "colorimetry.ron"))
    g.set("illuminant.spec", "A")  # a bare word is a string, as with --set
    g.set("illuminant.spec", '"daylight:4000"')  # or quoted RON
    with pytest.raises(specgraph.GraphError) as info:
        g.set("xyz.observer", "CIE1931_3")
    assert info.value.problems[0].code == "bad-param"
    # A refused change leaves the graph as it was.
    r = g.run(targets=["xyz"])
    assert r["illuminant"].name == "daylight:4000"
    with pytest.raises(specgraph.GraphError):
        g.set("nosuch.spec", "A")
    with pytest.raises(ValueError, match="has no outputs|Illuminant"):
        g.set("illuminant", specgraph.Image(np.zeros((2, 2, 3), np.float32)))


def test_exr_round_trip_is_bit_exact(tmp_path):
    wl = np.arange(380, 781, 5.0)
    a = np.random.default_rng(5).uniform(0, 2, (3, 4, wl.size)).astype(np.float32)
    path = tmp_path / "s.exr"
    specgraph.write_exr(path, specgraph.Image(a, wavelengths=wl), compression="piz", kind="emissive")
    b = specgraph.read_exr(path)
    assert np.array_equal(np.asarray(b).view(np.uint32), a.view(np.uint32))
    assert b.channels[0] == "380.0nm"
    assert b.attrs.get("spectral_kind") == "emissive"
