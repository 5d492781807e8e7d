import { describe, expect, it } from "vitest";
import { applyF32, code, exposed, halfToFloat, lab } from "./plan";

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
