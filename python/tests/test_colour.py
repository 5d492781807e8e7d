"""Interoperability with colour-science (a test dependency only; issue 13, must-show 2).

The expectations are colour-science's own computations on the spectra specgraph used:
`colour.sd_to_XYZ(..., method="Integration")` is the CIE 015 sum k·Σ S(λ) x̄(λ) R(λ) Δλ with
k = 100 / Σ S(λ) ȳ(λ) Δλ, on the 5 nm grid (specgraph's `integration: Grid`), and
`colour.XYZ_to_sRGB` is IEC 61966-2-1 from the sRGB primaries and D65 white."""

from __future__ import annotations

import numpy as np
import pytest

import specgraph
from conftest import project

colour = pytest.importorskip("colour")


def _shape():
    return colour.SpectralShape(380, 780, 5)


def _cmfs():
    return colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(_shape())


def test_colorchecker_xyz_and_srgb_equal_colour_science(tmp_path):
    g = specgraph.load(project(tmp_path, "srgb.ron"))
    r = g.run()
    spectra, xyz, srgb, light = r["spectra"], r["xyz"], r["srgb"], r["illuminant"]
    assert spectra.shape == (24, 81)
    np.testing.assert_array_equal(spectra.wavelengths, np.arange(380, 781, 5))
    illuminant = colour.SpectralDistribution(dict(zip(light.wavelengths, np.asarray(light))))
    cmfs = _cmfs()
    expected = np.array(
        [
            colour.sd_to_XYZ(
                colour.SpectralDistribution(dict(zip(spectra.wavelengths, np.asarray(row)))),
                cmfs,
                illuminant,
                method="Integration",
            )
            for row in spectra
        ]
    )
    assert xyz.names == spectra.names
    assert np.max(np.abs(np.asarray(xyz) - expected)) < 1e-4

    # sRGB: colour-science's linear values, clipped to [0, 1] (specgraph's `gamut: Clip`),
    # then the sRGB curve; the white is the sRGB white, so no adaptation happens. specgraph
    # derives the XYZ → RGB matrix from the sRGB primaries and white; colour-science's
    # `XYZ_to_sRGB` uses IEC 61966-2-1's matrix rounded to 4 decimals, which moves the encoded
    # values by up to ~2e-4. With the derived matrix (colour's own option) they agree to 1e-4.
    white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    assert srgb.shape == (24, 3)
    rounded = colour.XYZ_to_sRGB(expected / 100, illuminant=white, apply_cctf_encoding=False)
    encoded = colour.cctf_encoding(np.clip(rounded, 0, 1), function="sRGB")
    assert np.max(np.abs(np.asarray(srgb) - encoded)) < 5e-4
    derived = colour.RGB_COLOURSPACES["sRGB"].copy()
    derived.use_derived_transformation_matrices(True)
    linear = colour.XYZ_to_RGB(expected / 100, derived, illuminant=white, apply_cctf_encoding=False)
    encoded = colour.cctf_encoding(np.clip(linear, 0, 1), function="sRGB")
    assert np.max(np.abs(np.asarray(srgb) - encoded)) < 1e-4


def test_colorimetry_graph_xyz_with_grid_integration(tmp_path):
    """The shipped colorimetry.ron with `--set xyz.integration=Grid` gives the same XYZ."""
    g = specgraph.load(project(tmp_path, "colorimetry.ron"))
    g.set("xyz.integration", "Grid")
    r = g.run(targets=["xyz"])
    spectra, xyz = r["spectra"], r["xyz"]
    light = r["illuminant"]
    illuminant = colour.SpectralDistribution(dict(zip(light.wavelengths, np.asarray(light))))
    cmfs = _cmfs()
    for name, row in zip(spectra.names, spectra):
        sd = colour.SpectralDistribution(dict(zip(spectra.wavelengths, np.asarray(row))))
        want = colour.sd_to_XYZ(sd, cmfs, illuminant, method="Integration")
        assert np.max(np.abs(xyz.row(name) - want)) < 1e-4, name
    assert not (tmp_path / "out").exists(), "targets=['xyz'] must not run the sinks"


def test_spectral_exr_from_write_exr_reads_back_in_colour_science(tmp_path):
    pytest.importorskip("OpenImageIO")
    rng = np.random.default_rng(7)
    wl = np.arange(400, 701, 10.0)
    values = rng.uniform(0.0, 1.0, size=(5, 7, wl.size)).astype(np.float32)
    img = specgraph.Image(values, wavelengths=wl)
    path = tmp_path / "spectral.exr"
    assert specgraph.write_exr(path, img) > 0
    components = colour.read_spectral_image_Fichet2021(str(path), additional_data=False)
    assert list(components) == ["T"], "a reflective image is the T component"
    got_wl, got = components["T"]
    np.testing.assert_allclose(got_wl, wl)
    assert got.shape == values.shape
    assert np.array_equal(np.asarray(got, dtype=np.float32), values)
    # specgraph's own reader gives the same bits and the grid back.
    back = specgraph.read_exr(path)
    np.testing.assert_array_equal(back.wavelengths, wl)
    assert np.array_equal(np.asarray(back), values)
