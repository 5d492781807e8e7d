import { describe, expect, it } from "vitest";
import { applyF32, ciede2000, code, exposed, halfToFloat, heatIndex, heatScale, lab, uvPrime } from "./plan";

// sRGB's 8-bit thresholds from the closed-form EOTF (IEC 61966-2-1): t_k = EOTF((k − ½)/255).
const eotf = (v: number) => (v <= 0.04045 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4));
const srgbThresholds = Array.from({ length: 255 }, (_, i) => eotf((i + 0.5) / 255));
const oetf = (v: number) => (v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055);

describe("code", () => {
  it("counting thresholds equals round(255 · OETF(v)) for the sRGB curve", () => {
    for (let i = 0; i <= 2000; i++) {
      const v = i / 2000;
      expect(code(srgbThresholds, v)).toBe(Math.round(255 * oetf(v)));
    }
  });
  it("clamps and sends NaN to 0", () => {
    expect(code(srgbThresholds, -1)).toBe(0);
    expect(code(srgbThresholds, 7)).toBe(255);
    expect(code(srgbThresholds, NaN)).toBe(0);
  });
});

describe("matrices", () => {
  it("the constant column multiplies 1 and exposure scales by 2^e", () => {
    const m = Float32Array.from([1, 2, 0.5, 0, 1, 0, 0, 0, 1]);
    expect(applyF32(m, 3, [1, 1])).toEqual([3.5, 1, 1]);
    expect(Array.from(exposed([1, 2, 3], 1))).toEqual([2, 4, 6]);
  });
});

describe("halves and Lab", () => {
  it("decodes IEEE halves", () => {
    expect(halfToFloat(0x3c00)).toBe(1);
    expect(halfToFloat(0xc000)).toBe(-2);
    expect(halfToFloat(0x0001)).toBe(Math.pow(2, -24));
    expect(halfToFloat(0x7bff)).toBe(65504);
  });
  it("white is L* = 100 and 18.42 % grey is L* = 50 (CIE 015)", () => {
    const n: [number, number, number] = [95.047, 100, 108.883];
    expect(lab(n, n)[0]).toBeCloseTo(100, 10);
    expect(lab([0.1842 * n[0], 18.42, 0.1842 * n[2]], n)[0]).toBeCloseTo(50, 1);
  });
});

// Sharma, G., Wu, W., Dalal, E. N. (2005) "The CIEDE2000 color-difference formula:
// implementation notes, supplementary test data, and mathematical observations", Color Res.
// Appl. 30(1):21–30, Table 1: all 34 pairs (L1, a1, b1, L2, a2, b2, ΔE00), the published values
// (as printed, 4 decimals). They exercise the hue wrap-around, C′ = 0 and the rotation term.
const SHARMA_2005: number[][] = [
  [50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425],
  [50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615],
  [50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412],
  [50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000],
  [50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000],
  [50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000],
  [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
  [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
  [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
  [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
  [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
  [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
  [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
  [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
  [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
  [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
  [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
  [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
  [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
  [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
  [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
  [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
  [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
  [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
  [60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644],
  [63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630],
  [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
  [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
  [22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373],
  [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
  [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
  [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
  [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
  [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
];

describe("ciede2000", () => {
  it("reproduces all 34 pairs of Sharma, Wu & Dalal (2005) Table 1 to their 4 decimals", () => {
    SHARMA_2005.forEach((p, i) => {
      const a: [number, number, number] = [p[0], p[1], p[2]];
      const b: [number, number, number] = [p[3], p[4], p[5]];
      const d = ciede2000(a, b);
      expect(Math.abs(d - p[6]), `pair ${i + 1}: ${d} vs ${p[6]}`).toBeLessThan(5e-5);
      // Symmetric in its arguments (Sharma et al. §3).
      expect(Math.abs(ciede2000(b, a) - d)).toBeLessThan(1e-12);
    });
  });
  it("is 0 for identical colours, including the neutral axis", () => {
    expect(ciede2000([50, 0, 0], [50, 0, 0])).toBe(0);
    expect(ciede2000([62, 12, -30], [62, 12, -30])).toBe(0);
  });
});

describe("u′v′ and the heat scale", () => {
  it("u′v′ of D65's published white (x, y = 0.3127, 0.3290) is (0.1978, 0.4683) (CIE 015:2018)", () => {
    const [x, y] = [0.3127, 0.329];
    const [u, v] = uvPrime([(x / y) * 100, 100, ((1 - x - y) / y) * 100]);
    expect(u).toBeCloseTo(0.19783, 4);
    expect(v).toBeCloseTo(0.46832, 4);
    expect(uvPrime([0, 0, 0])).toEqual([0, 0]);
  });
  it("the scale runs from viridis' first to its last colour; the index rounds and clamps", () => {
    const s = heatScale();
    expect(Array.from(s.subarray(0, 3))).toEqual([0x44, 0x01, 0x54]);
    expect(Array.from(s.subarray(255 * 4, 255 * 4 + 3))).toEqual([0xfd, 0xe7, 0x25]);
    expect(heatIndex(5, 10)).toBe(128);
    expect(heatIndex(-1, 10)).toBe(0);
    expect(heatIndex(99, 10)).toBe(255);
    expect(heatIndex(NaN, 10)).toBe(0);
  });
});
