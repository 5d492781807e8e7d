"""Independent reference values for specgraph's colorimetry tests, computed with colour-science.

Run (needs `pip install colour-science scipy`, e.g. into bench/.venv):
    bench/.venv/bin/python bench/reference/colour_reference.py
It writes the CSV fixtures in nodes/tests/fixtures/. The Rust tests read those files and never call
Python. Everything here uses colour-science's own data objects (not specgraph's CSV copies) and its
own interpolators and integrators, so the expectation is independent of the code under test.
"""

import csv
import os
import warnings

import numpy as np

warnings.filterwarnings("ignore")
import colour  # noqa: E402
from colour import SpectralShape  # noqa: E402
from colour.algebra import LinearInterpolator, SpragueInterpolator  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "..", "nodes", "tests", "fixtures")
os.makedirs(OUT, exist_ok=True)

CMFS = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
CHART = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
ILLUMINANTS = ["D65", "A", "D50", "FL11"]


def integrate(sds, illuminant, shape):
    """CIE 015:2018 eq. 7.1-7.3 by plain summation on `shape` (colour's 'Integration' method),
    Y of the perfect reflecting diffuser = 100."""
    cmfs = CMFS.copy().align(shape)
    return [
        colour.sd_to_XYZ(sd, cmfs=cmfs, illuminant=illuminant, method="Integration")
        for sd in sds
    ]


rows = []
for name in ILLUMINANTS:
    illum = colour.SDS_ILLUMINANTS[name]
    # (a) 1 nm: reflectances Sprague-interpolated (CIE 167), the illuminant linearly (its
    #     lines must not ring), CMFs at their native 1 nm, summed at 1 nm over 380-780 nm.
    s1 = SpectralShape(380, 780, 1)
    ill1 = illum.copy().interpolate(s1, interpolator=LinearInterpolator).trim(s1)
    sds1 = [
        sd.copy().interpolate(s1, interpolator=SpragueInterpolator).trim(s1)
        for sd in CHART.values()
    ]
    for patch, xyz in zip(CHART.keys(), integrate(sds1, ill1, s1)):
        rows.append([name, "fine_1nm", patch, *xyz])
    # (b) 5 nm: the tables as published (5 nm), CMFs sub-sampled, summed at 5 nm.
    s5 = SpectralShape(380, 780, 5)
    ill5 = illum.copy().trim(s5)
    sds5 = [sd.copy().trim(s5) for sd in CHART.values()]
    for patch, xyz in zip(CHART.keys(), integrate(sds5, ill5, s5)):
        rows.append([name, "sum_5nm", patch, *xyz])

with open(os.path.join(OUT, "colorchecker_xyz_colour_science.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["illuminant", "method", "patch", "X", "Y", "Z"])
    for r in rows:
        w.writerow(r[:3] + [f"{v:.10f}" for v in r[3:]])

# D-series (CIE 015:2018 eq. 4.7-4.11) and Planck (c2 = 1.4388e-2 m K, CIE 015) on 380-780 / 5 nm.
s5 = SpectralShape(380, 780, 5)
cols = {}
for t in [4000, 5000, 6504, 10000]:
    xy = colour.temperature.CCT_to_xy_CIE_D(t)
    for rounding in (True, False):
        sd = colour.sd_CIE_illuminant_D_series(xy, M1_M2_rounding=rounding)
        sd = sd.copy().trim(s5)
        cols[f"D{t}{'' if rounding else '_unrounded'}"] = sd.values
bb = colour.sd_blackbody(2856, s5, c2=1.4388e-2)
cols["planck_2856"] = 100 * bb.values / bb[560]
with open(os.path.join(OUT, "illuminant_spd_colour_science.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["wavelength_nm", *cols])
    for i, wl in enumerate(s5.wavelengths):
        w.writerow([f"{wl:g}"] + [f"{cols[k][i]:.10f}" for k in cols])

misc = []
# CCT and Duv of D65 (table, 5 nm, CIE 1931 2 deg).
d65 = colour.SDS_ILLUMINANTS["D65"].copy().trim(s5)
xyz = colour.sd_to_XYZ(d65, cmfs=CMFS.copy().align(s5), method="Integration")
xy = colour.XYZ_to_xy(xyz)
uv = colour.xy_to_UCS_uv(xy)
misc.append(["d65_x", xy[0]])
misc.append(["d65_y", xy[1]])
cct, duv = colour.temperature.uv_to_CCT_Ohno2013(uv)
misc += [["d65_cct_ohno2013", cct], ["d65_duv_ohno2013", duv]]
cct_r, duv_r = colour.temperature.uv_to_CCT_Robertson1968(uv)
misc += [["d65_cct_robertson1968", cct_r], ["d65_duv_robertson1968", duv_r]]
for t, d in [(2856, 0.0), (6504, 0.003), (4000, -0.01)]:
    uv2 = colour.temperature.CCT_to_uv_Ohno2013([t, d])
    misc += [[f"uv_ohno2013_{t}_{d}_u", uv2[0]], [f"uv_ohno2013_{t}_{d}_v", uv2[1]]]
    uv3 = colour.temperature.CCT_to_uv_Robertson1968([t, d])
    misc += [[f"uv_robertson1968_{t}_{d}_u", uv3[0]], [f"uv_robertson1968_{t}_{d}_v", uv3[1]]]

# RGB <-> XYZ matrices of the four spaces (derived from their primaries and white).
for key, space in [
    ("srgb", "sRGB"),
    ("adobe_rgb", "Adobe RGB (1998)"),
    ("display_p3", "Display P3"),
    ("rec2020", "ITU-R BT.2020"),
]:
    m = colour.RGB_COLOURSPACES[space].matrix_RGB_to_XYZ
    for i in range(3):
        for j in range(3):
            misc.append([f"{key}_rgb_to_xyz_{i}{j}", m[i, j]])
with open(os.path.join(OUT, "misc_colour_science.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["key", "value"])
    for k, v in misc:
        w.writerow([k, f"{float(v):.12g}"])

# sRGB (IEC 61966-2-1) 8-bit codes of the Ohta chart under D65, from the 1 nm XYZ above. The
# source white is the sRGB white (D65, 0.3127, 0.3290), so no chromatic adaptation is applied.
with open(os.path.join(OUT, "colorchecker_srgb_colour_science.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["patch", "R", "G", "B", "R_lin", "G_lin", "B_lin"])
    for r in rows:
        if r[0] == "D65" and r[1] == "fine_1nm":
            XYZ = np.array(r[3:]) / 100
            lin = colour.XYZ_to_RGB(XYZ, "sRGB", apply_cctf_encoding=False)
            enc = colour.XYZ_to_sRGB(XYZ)
            codes = np.round(np.clip(enc, 0, 1) * 255).astype(int)
            w.writerow([r[2], *codes, *[f"{v:.10f}" for v in lin]])

# Chromatic adaptation (issue 15): the Ohta chart under A (the 5 nm CIE 015 sum above, Y = 100),
# adapted to the sRGB white (D65, xy 0.3127, 0.3290) by colour-science's von Kries-type CATs with
# complete adaptation, then linear sRGB (white = 1). Both whites on the Y = 1 scale, as
# chromatic_adaptation_VonKries expects (it does not normalise them itself).
from colour.adaptation import chromatic_adaptation_VonKries  # noqa: E402

srgb = colour.RGB_COLOURSPACES["sRGB"]
XYZ_wr = colour.xy_to_XYZ(srgb.whitepoint)
s5 = SpectralShape(380, 780, 5)
ill_a = colour.SDS_ILLUMINANTS["A"].copy().trim(s5)
ones = colour.SpectralDistribution(dict(zip(s5.wavelengths, np.ones(len(s5.wavelengths)))))
XYZ_w = integrate([ones], ill_a, s5)[0] / 100
with open(os.path.join(OUT, "colorchecker_adapted_colour_science.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["cat", "patch", "R_lin", "G_lin", "B_lin"])
    for cat, transform in [
        ("VonKries", "Von Kries"),
        ("Bradford", "Bradford"),
        ("Cat02", "CAT02"),
        ("Cat16", "CAT16"),
    ]:
        for r in rows:
            if r[0] == "A" and r[1] == "sum_5nm":
                XYZ = np.array(r[3:]) / 100
                adapted = chromatic_adaptation_VonKries(XYZ, XYZ_w, XYZ_wr, transform=transform)
                lin = colour.XYZ_to_RGB(
                    adapted, srgb, chromatic_adaptation_transform=None, apply_cctf_encoding=False
                )
                w.writerow([cat, r[2], *[f"{v:.10f}" for v in lin]])

# Sprague (CIE 167:2005) interpolation of two Ohta patches from 5 nm to 1 nm.
s1 = SpectralShape(380, 780, 1)
with open(os.path.join(OUT, "sprague_colour_science.csv"), "w", newline="") as f:
    w = csv.writer(f)
    keys = ["dark skin", "blue"]
    sds = [CHART[k].copy().interpolate(s1, interpolator=SpragueInterpolator) for k in keys]
    w.writerow(["wavelength_nm", *keys])
    for wl in s1.wavelengths:
        w.writerow([f"{wl:g}"] + [f"{sd[wl]:.12f}" for sd in sds])

# CIEDE2000 of the Sharma, Wu & Dalal (2005) pairs by colour-science, to cross-check the typed table.
print("colour-science version", colour.__version__)
