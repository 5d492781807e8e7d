// The page's data (built by `specgraph view` in Rust: cli/src/view_cmd.rs) and the few pure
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
  kind: "cie" | "daylight" | "blackbody";
  cct: number | null;
  /** Row-major 3 × cols: stored bands (+ constant 1) → XYZ, Y = 100 for the perfect diffuser. */
  xyz: number[];
  white: [number, number, number];
  /** Per profile (Meta.profiles order), row-major 3 × cols → linear display RGB. */
  rgb: number[][];
}

export interface Meta {
  file: string;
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
