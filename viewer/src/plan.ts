// The page's data (built by `specgraph view` in Rust: cli/src/view/page.rs) and the few pure
// functions the page applies to it. No colour science is done here: every matrix, white and
// threshold comes from Rust's `relight_plan`; this file only multiplies, clips and counts.

export interface Encoding {
  profile: string;
  gamut: "Clip" | "PreserveHue";
  luminance: [number, number, number];
}

export interface Profile {
  id: string;
  name: string;
  encoding: Encoding;
  /** Per channel, the 8-bit decision thresholds t_1 … t_255 (code = #{k : v ≥ t_k}). */
  thresholds: [number[], number[], number[]];
}

export interface Illuminant {
  spec: string;
  label: string;
  /** "file": a table given to `specgraph view --illuminant FILE`, `spec` its file stem. */
  kind: "cie" | "file" | "daylight" | "blackbody";
  cct: number | null;
  /** Row-major 3 × cols: stored bands (+ constant 1) → XYZ, Y = 100 for the perfect diffuser. */
  xyz: number[];
  white: [number, number, number];
  /** Per profile (Meta.profiles order), row-major 3 × cols → linear display RGB. */
  rgb: number[][];
}

export interface Meta {
  file: string;
  /** The observer of every XYZ map (relight's default). */
  observer: string;
  /** Its spectral locus, (λ nm, u′, v′), 380–700 nm at 1 nm, computed in Rust from the CMFs. */
  locus: [number, number, number][];
  width: number;
  height: number;
  upload_width: number;
  upload_height: number;
  downscale: number;
  channels: number;
  cols: number;
  band_names: string[];
  format: "f32" | "f16";
  server: boolean;
  defaults: [string, string];
  profiles: Profile[];
  illuminants: Illuminant[];
}

/** The 3 × cols matrix scaled by 2^exposure (exposure e stops = y_white / 2^e). */
export function exposed(m: number[], stops: number): Float32Array {
  const k = Math.pow(2, stops);
  return Float32Array.from(m, (v) => (stops === 0 ? v : v * k));
}

/** M · b with the constant 1 appended when M has one column more than b, summed in f32 in
 * the order k = 0…cols−1, as the Rust kernel does. */
export function applyF32(m: Float32Array, cols: number, b: ArrayLike<number>): [number, number, number] {
  const f = Math.fround;
  const out: [number, number, number] = [0, 0, 0];
  for (let r = 0; r < 3; r++) {
    let acc = 0;
    for (let k = 0; k < cols; k++) {
      const x = k < b.length ? b[k] : 1;
      acc = f(acc + f(m[r * cols + k] * x));
    }
    out[r] = acc;
  }
  return out;
}

/** M · b in f64 (the probe's XYZ). */
export function applyF64(m: number[], cols: number, b: ArrayLike<number>): [number, number, number] {
  const out: [number, number, number] = [0, 0, 0];
  for (let r = 0; r < 3; r++) {
    let acc = 0;
    for (let k = 0; k < cols; k++) acc += m[r * cols + k] * (k < b.length ? b[k] : 1);
    out[r] = acc;
  }
  return out;
}

/** The 8-bit code of a linear value: clamp to [0, 1] (NaN → 0), count the thresholds ≤ v. */
export function code(thresholds: number[], v: number): number {
  const x = v >= 0 ? Math.min(v, 1) : 0;
  let lo = 0;
  let hi = thresholds.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (x >= thresholds[mid]) lo = mid + 1;
    else hi = mid;
  }
  return lo;
}

/** CIELAB (CIE 015:2018 §8.2.1) relative to `n`, for the probe's read-out only; the same
 * formula as nodes/src/colour/lab.rs. */
export function lab(xyz: [number, number, number], n: [number, number, number]): [number, number, number] {
  const d = 6 / 29;
  const f = (t: number) => (t > d * d * d ? Math.cbrt(t) : t / (3 * d * d) + 4 / 29);
  const [fx, fy, fz] = [f(xyz[0] / n[0]), f(xyz[1] / n[1]), f(xyz[2] / n[2])];
  return [116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)];
}

/** CIE 1976 UCS u′, v′ of XYZ (CIE 015:2018 eq. 8.12, the projection nodes/src/colour/xyz.rs
 * `uv_prime` does); (0, 0) for black. */
export function uvPrime(xyz: [number, number, number]): [number, number] {
  const d = xyz[0] + 15 * xyz[1] + 3 * xyz[2];
  return d > 0 ? [(4 * xyz[0]) / d, (9 * xyz[1]) / d] : [0, 0];
}

/** CIEDE2000 ΔE00 with k_L = k_C = k_H = 1, Sharma, Wu & Dalal (2005) Color Res. Appl.
 * 30(1):21–30, eq. 1–21 with their notes on the hue wrap-around and C′ = 0 (the probe's
 * read-out; the heat map's GLSL copy is `DE2000` in main.ts, and the Rust reference is
 * nodes/src/colour/difference.rs). */
export function ciede2000(lab1: [number, number, number], lab2: [number, number, number]): number {
  const [l1, a1, b1] = lab1;
  const [l2, a2, b2] = lab2;
  const deg = Math.PI / 180;
  const p7 = (c: number) => Math.pow(c, 7);
  const k = p7(25);
  // eq. 2–7: a′ stretches a* near the neutral axis; C′, h′ in degrees [0, 360).
  const cb = (Math.hypot(a1, b1) + Math.hypot(a2, b2)) / 2;
  const g = 0.5 * (1 - Math.sqrt(p7(cb) / (p7(cb) + k)));
  const a1p = (1 + g) * a1;
  const a2p = (1 + g) * a2;
  const c1p = Math.hypot(a1p, b1);
  const c2p = Math.hypot(a2p, b2);
  const hue = (b: number, ap: number) => {
    if (b === 0 && ap === 0) return 0;
    const h = Math.atan2(b, ap) / deg;
    return h < 0 ? h + 360 : h;
  };
  const h1p = hue(b1, a1p);
  const h2p = hue(b2, a2p);
  // eq. 8–11
  const dlp = l2 - l1;
  const dcp = c2p - c1p;
  let dhp = 0;
  if (c1p * c2p !== 0) {
    dhp = h2p - h1p;
    if (dhp > 180) dhp -= 360;
    else if (dhp < -180) dhp += 360;
  }
  const dH = 2 * Math.sqrt(c1p * c2p) * Math.sin((dhp * deg) / 2);
  // eq. 12–21
  const lbp = (l1 + l2) / 2;
  const cbp = (c1p + c2p) / 2;
  let hbp: number;
  if (c1p * c2p === 0) hbp = h1p + h2p;
  else if (Math.abs(h1p - h2p) <= 180) hbp = (h1p + h2p) / 2;
  else if (h1p + h2p < 360) hbp = (h1p + h2p + 360) / 2;
  else hbp = (h1p + h2p - 360) / 2;
  const t =
    1 -
    0.17 * Math.cos((hbp - 30) * deg) +
    0.24 * Math.cos(2 * hbp * deg) +
    0.32 * Math.cos((3 * hbp + 6) * deg) -
    0.2 * Math.cos((4 * hbp - 63) * deg);
  const dtheta = 30 * Math.exp(-Math.pow((hbp - 275) / 25, 2));
  const rc = 2 * Math.sqrt(p7(cbp) / (p7(cbp) + k));
  const l50 = (lbp - 50) * (lbp - 50);
  const sl = 1 + (0.015 * l50) / Math.sqrt(20 + l50);
  const sc = 1 + 0.045 * cbp;
  const sh = 1 + 0.015 * cbp * t;
  const rt = -Math.sin(2 * dtheta * deg) * rc;
  const [x, y, z] = [dlp / sl, dcp / sc, dH / sh];
  return Math.sqrt(Math.max(0, x * x + y * y + z * z + rt * y * z));
}

/** The heat map's colour scale: 256 sRGB codes, piecewise linear through matplotlib's viridis
 * at 0, ¼, ½, ¾, 1 (#440154 #3b528b #21918c #5ec962 #fde725; ordered in lightness, readable
 * by the colour-blind). Entry k is ΔE = k/255 × the scale's maximum. The shader samples this
 * table as a texture and the legend draws it, so there is one definition. */
export function heatScale(): Uint8Array {
  const stops = [
    [0x44, 0x01, 0x54],
    [0x3b, 0x52, 0x8b],
    [0x21, 0x91, 0x8c],
    [0x5e, 0xc9, 0x62],
    [0xfd, 0xe7, 0x25],
  ];
  const out = new Uint8Array(256 * 4);
  for (let k = 0; k < 256; k++) {
    const s = (k / 255) * (stops.length - 1);
    const i = Math.min(stops.length - 2, Math.floor(s));
    const f = s - i;
    for (let c = 0; c < 3; c++) out[k * 4 + c] = Math.round(stops[i][c] + f * (stops[i + 1][c] - stops[i][c]));
    out[k * 4 + 3] = 255;
  }
  return out;
}

/** The heat-scale entry of ΔE on a scale of `max`: round(255 ΔE / max), clamped; NaN → 0. */
export function heatIndex(de: number, max: number): number {
  const k = Math.round((de / max) * 255);
  return k >= 0 ? Math.min(k, 255) : 0;
}

/** IEEE half → number (the --html file embeds the bands as little-endian halves). */
export function halfToFloat(h: number): number {
  const s = h & 0x8000 ? -1 : 1;
  const e = (h >> 10) & 0x1f;
  const m = h & 0x3ff;
  if (e === 0) return s * m * Math.pow(2, -24);
  if (e === 31) return m ? NaN : s * Infinity;
  return s * (1 + m / 1024) * Math.pow(2, e - 15);
}

/** Base64 → bytes. */
export function fromBase64(b64: string): Uint8Array {
  const bin = atob(b64.trim());
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}
