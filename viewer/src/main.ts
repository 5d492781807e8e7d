// specgraph view: the bands as float textures, one 3×C matrix per illuminant from Rust, and a
// shader that does matrix → gamut → 8-bit code exactly as nodes/src/display/encode.rs does
// (the code is the count of the transfer curve's decision thresholds at or below the clipped
// linear value, so the shader needs no transfer formula and matches the Rust kernel's codes).
import { applyF32, applyF64, code, exposed, fromBase64, halfToFloat, lab, type Meta } from "./plan";

const meta: Meta = JSON.parse(document.getElementById("specgraph-meta")!.textContent!);
const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
const canvas = $<HTMLCanvasElement>("view");
const status = $<HTMLSpanElement>("status");
const W = meta.upload_width;
const H = meta.upload_height;
const N = meta.channels;
const C = meta.cols;
const LAYERS = Math.ceil(C / 4);

canvas.width = W;
canvas.height = H;
// One image pixel per CSS pixel (the opening-state contract), whatever the device ratio.
canvas.style.width = `${W}px`;
canvas.style.height = `${H}px`;
if (meta.downscale > 1) status.textContent = `preview at 1/${meta.downscale} (${meta.width}×${meta.height} uploaded as ${W}×${H})`;

const gl = canvas.getContext("webgl2", { preserveDrawingBuffer: true, antialias: false, premultipliedAlpha: false })!;
if (!gl) throw new Error("WebGL2 is not available");

// --- the bands: C channels (with the constant 1 of an affine W_v as channel N) in LAYERS
// RGBA layers of a 2D array texture. f32 when served, halves in a self-contained page.
async function loadBands(): Promise<Float32Array> {
  if (meta.format === "f16") {
    const bytes = fromBase64(document.getElementById("specgraph-bands")!.textContent!);
    const h = new Uint16Array(bytes.buffer, bytes.byteOffset, bytes.byteLength / 2);
    return Float32Array.from(h, halfToFloat);
  }
  const r = await fetch("/api/bands");
  return new Float32Array(await r.arrayBuffer());
}
const bands = await loadBands();
{
  const tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D_ARRAY, tex);
  gl.texStorage3D(gl.TEXTURE_2D_ARRAY, 1, gl.RGBA32F, W, H, LAYERS);
  const layer = new Float32Array(W * H * 4);
  for (let l = 0; l < LAYERS; l++) {
    for (let p = 0; p < W * H; p++) {
      for (let c = 0; c < 4; c++) {
        const k = l * 4 + c;
        layer[p * 4 + c] = k < N ? bands[p * N + k] : k === N ? 1 : 0;
      }
    }
    gl.texSubImage3D(gl.TEXTURE_2D_ARRAY, 0, 0, 0, l, W, H, 1, gl.RGBA, gl.FLOAT, layer);
  }
  for (const p of [gl.TEXTURE_MIN_FILTER, gl.TEXTURE_MAG_FILTER]) gl.texParameteri(gl.TEXTURE_2D_ARRAY, p, gl.NEAREST);
}

const VS = `#version 300 es
void main() { vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)); gl_Position = vec4(p * 2.0 - 1.0, 0, 1); }`;
const FS = `#version 300 es
precision highp float; precision highp int; precision highp sampler2DArray;
uniform sampler2DArray uBands; uniform highp sampler2D uThresh;
uniform vec4 uM[${3 * LAYERS}]; uniform vec4 uMB[${3 * LAYERS}];
uniform int uH; uniform int uPreserve; uniform int uOog; uniform int uAB; uniform float uSplit; uniform vec3 uLum;
out vec4 o;
vec3 linear(ivec2 px, bool b) {
  vec3 acc = vec3(0);
  for (int l = 0; l < ${LAYERS}; l++) {
    vec4 t = texelFetch(uBands, ivec3(px, l), 0);
    for (int r = 0; r < 3; r++) acc[r] += dot(b ? uMB[r * ${LAYERS} + l] : uM[r * ${LAYERS} + l], t);
  }
  return acc;
}
float code(float v, int ch) {
  float x = v >= 0.0 ? min(v, 1.0) : 0.0;
  int c = 0;
  for (int s = 128; s >= 1; s >>= 1) {
    int k = c + s;
    if (k <= 255 && x >= texelFetch(uThresh, ivec2(k - 1, ch), 0).r) c = k;
  }
  return float(c);
}
bool outside(vec3 c) { return any(lessThan(c, vec3(-1e-4))) || any(greaterThan(c, vec3(1.0 + 1e-4))) || any(isnan(c)); }
vec3 preserve(vec3 c) {
  if (all(greaterThanEqual(c, vec3(0))) && all(lessThanEqual(c, vec3(1)))) return c;
  float y = clamp(dot(uLum, c), 0.0, 1.0); float t = 1.0;
  for (int i = 0; i < 3; i++) { if (c[i] < 0.0) t = min(t, y / (y - c[i])); else if (c[i] > 1.0) t = min(t, (1.0 - y) / (c[i] - y)); }
  t = clamp(t, 0.0, 1.0);
  return clamp(vec3(y) + t * (c - vec3(y)), 0.0, 1.0);
}
void main() {
  ivec2 px = ivec2(int(gl_FragCoord.x), uH - 1 - int(gl_FragCoord.y));
  bool b = uAB == 1 && gl_FragCoord.x >= uSplit;
  vec3 c = linear(px, b);
  bool out_ = outside(c);
  if (uPreserve == 1 && out_) c = preserve(c);
  vec3 q = vec3(code(c.r, 0), code(c.g, 1), code(c.b, 2));
  if (uOog == 1 && out_) q = vec3(255.0, 0.0, 255.0);
  if (uAB == 1 && abs(gl_FragCoord.x - uSplit) < 0.5) q = vec3(255.0);
  o = vec4(q / 255.0, 1.0);
}`;
function shader(type: number, src: string) {
  const s = gl.createShader(type)!;
  gl.shaderSource(s, src);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s) ?? "shader");
  return s;
}
const prog = gl.createProgram()!;
gl.attachShader(prog, shader(gl.VERTEX_SHADER, VS));
gl.attachShader(prog, shader(gl.FRAGMENT_SHADER, FS));
gl.linkProgram(prog);
if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog) ?? "link");
gl.useProgram(prog);
const U = (n: string) => gl.getUniformLocation(prog, n);
gl.uniform1i(U("uBands"), 0);
gl.uniform1i(U("uThresh"), 1);
gl.uniform1i(U("uH"), H);
gl.bindVertexArray(gl.createVertexArray());

// Thresholds of the current profile: a 255 × 3 R32F texture (exact f32 comparisons).
const threshTex = gl.createTexture();
function uploadThresholds(pi: number) {
  const t = meta.profiles[pi].thresholds;
  const data = new Float32Array(255 * 3);
  for (let c = 0; c < 3; c++) data.set(t[c], c * 255);
  gl.activeTexture(gl.TEXTURE1);
  gl.bindTexture(gl.TEXTURE_2D, threshTex);
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.R32F, 255, 3, 0, gl.RED, gl.FLOAT, data);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  gl.activeTexture(gl.TEXTURE0);
}

// --- state and controls
const state = { ill: 0, illB: 0, profile: 0, exposure: 0, oog: false, ab: false, split: W / 2, probe: null as null | [number, number] };
const illSel = $<HTMLSelectElement>("illuminant");
const illBSel = $<HTMLSelectElement>("illuminantB");
const cct = $<HTMLInputElement>("cct");
const cctv = $<HTMLSpanElement>("cctv");
const expo = $<HTMLInputElement>("exposure");
const profSel = $<HTMLSelectElement>("profile");
const cie = meta.illuminants.map((e, i) => [e, i] as const).filter(([e]) => e.kind === "cie");
for (const sel of [illSel, illBSel]) {
  for (const [e, i] of cie) sel.add(new Option(e.label, String(i)));
  sel.add(new Option("daylight (CCT slider)", "daylight"));
  sel.add(new Option("blackbody (CCT slider)", "blackbody"));
}
meta.profiles.forEach((p, i) => profSel.add(new Option(p.name, String(i))));
const find = (spec: string) => meta.illuminants.findIndex((e) => e.spec.toLowerCase() === spec.toLowerCase());
const byCct = (kind: string, t: number) => meta.illuminants.findIndex((e) => e.kind === kind && e.cct === t);

function fromControls() {
  const v = illSel.value;
  state.ill = v === "daylight" || v === "blackbody" ? byCct(v, Number(cct.value)) : Number(v);
  state.illB = Number(illBSel.value === "daylight" || illBSel.value === "blackbody" ? byCct(illBSel.value, Number(cct.value)) : illBSel.value);
  cctv.textContent = `${cct.value} K`;
  state.exposure = Number(expo.value) || 0;
  const pi = Number(profSel.value);
  if (pi !== state.profile) uploadThresholds(pi);
  state.profile = pi;
  state.oog = $<HTMLInputElement>("oog").checked;
  state.ab = $<HTMLInputElement>("ab").checked;
  draw();
}
for (const el of [illSel, illBSel, profSel, $("oog"), $("ab")]) el.addEventListener("change", fromControls);
for (const el of [cct, expo]) el.addEventListener("input", fromControls);

function setMatrix(name: string, m: Float32Array) {
  const v = new Float32Array(3 * LAYERS * 4);
  for (let r = 0; r < 3; r++) for (let k = 0; k < C; k++) v[(r * LAYERS + (k >> 2)) * 4 + (k & 3)] = m[r * C + k];
  gl.uniform4fv(U(name), v);
}
const matrixOf = (i: number) => exposed(meta.illuminants[i].rgb[state.profile], state.exposure);

function draw() {
  const enc = meta.profiles[state.profile].encoding;
  setMatrix("uM", matrixOf(state.ill));
  setMatrix("uMB", matrixOf(state.illB));
  gl.uniform1i(U("uPreserve"), enc.gamut === "PreserveHue" ? 1 : 0);
  gl.uniform3fv(U("uLum"), enc.luminance);
  gl.uniform1i(U("uOog"), state.oog ? 1 : 0);
  gl.uniform1i(U("uAB"), state.ab ? 1 : 0);
  gl.uniform1f(U("uSplit"), state.split);
  gl.viewport(0, 0, W, H);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  showProbe();
}

// --- the probe: XYZ (Rust's XYZ map, f64), CIELAB against the illuminant's white, display codes
function probe(x: number, y: number) {
  const b = bands.subarray((y * W + x) * N, (y * W + x + 1) * N);
  const e = meta.illuminants[state.ill];
  const xyz = applyF64(e.xyz, C, b);
  const p = meta.profiles[state.profile];
  const lin = applyF32(matrixOf(state.ill), C, b);
  const rgb = lin.map((v, c) => code(p.thresholds[c], v));
  return { x, y, illuminant: e.spec, xyz, lab: lab(xyz, e.white), linear: lin, rgb };
}
function showProbe() {
  if (!state.probe) return;
  const r = probe(...state.probe);
  const f = (a: number[], d: number) => a.map((v) => v.toFixed(d)).join(", ");
  $("probe").textContent = `(${r.x}, ${r.y}) under ${r.illuminant}: XYZ ${f(r.xyz, 4)}  L*a*b* ${f(r.lab, 2)}  ${meta.profiles[state.profile].name} ${r.rgb.join(", ")}`;
}
canvas.addEventListener("click", (ev) => {
  const rect = canvas.getBoundingClientRect();
  const x = Math.floor(((ev.clientX - rect.left) / rect.width) * W);
  const y = Math.floor(((ev.clientY - rect.top) / rect.height) * H);
  if (state.ab && ev.shiftKey) state.split = x;
  state.probe = [Math.min(W - 1, Math.max(0, x)), Math.min(H - 1, Math.max(0, y))];
  draw();
});

// Keyboard: arrows step the illuminant (or the CCT on the slider), e/E exposure, a A/B.
window.addEventListener("keydown", (ev) => {
  if (ev.target instanceof HTMLInputElement || ev.target instanceof HTMLSelectElement) return;
  if (ev.key === "ArrowRight" || ev.key === "ArrowLeft") {
    const d = ev.key === "ArrowRight" ? 1 : -1;
    if (illSel.value === "daylight" || illSel.value === "blackbody") cct.value = String(Number(cct.value) + d * 100);
    else illSel.selectedIndex = Math.min(illSel.options.length - 1, Math.max(0, illSel.selectedIndex + d));
  } else if (ev.key === "e" || ev.key === "E") {
    expo.value = String((Number(expo.value) || 0) + (ev.key === "e" ? -0.5 : 0.5));
  } else if (ev.key === "a") {
    $<HTMLInputElement>("ab").checked = !$<HTMLInputElement>("ab").checked;
  } else return;
  fromControls();
});

// Save PNG: served, the Rust relight of the same settings (byte-identical to `specgraph relight`
// with `--illuminant S --display P --y-white 100/2^e`); self-contained, the canvas's pixels.
$("save").addEventListener("click", () => {
  const e = meta.illuminants[state.ill];
  const a = document.createElement("a");
  a.download = `relit_${e.spec.replace(":", "_")}.png`;
  if (meta.server) {
    const q = new URLSearchParams({ illuminant: e.spec, display: meta.profiles[state.profile].id, exposure: String(state.exposure) });
    a.href = `/api/png?${q}`;
    a.click();
  } else {
    canvas.toBlob((blob) => {
      if (!blob) return;
      a.href = URL.createObjectURL(blob);
      a.click();
    }, "image/png");
  }
});

// The opening state: D65, sRGB, exposure 0, relight's defaults.
illSel.value = String(find(meta.defaults[0]));
illBSel.value = String(find("A") >= 0 ? find("A") : find(meta.defaults[0]));
profSel.value = String(meta.profiles.findIndex((p) => p.id === meta.defaults[1]));
state.profile = -1;
fromControls();

// For tests and the benchmark: the canvas's codes (RGB, rows top to bottom), the probe, and
// the time from a slider change to pixels read back.
function readPixels(): string {
  const rgba = new Uint8Array(W * H * 4);
  gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
  const rgb = new Uint8Array(W * H * 3);
  for (let y = 0; y < H; y++)
    for (let x = 0; x < W; x++)
      for (let c = 0; c < 3; c++) rgb[(y * W + x) * 3 + c] = rgba[((H - 1 - y) * W + x) * 4 + c];
  let s = "";
  for (let i = 0; i < rgb.length; i += 0x8000) s += String.fromCharCode(...rgb.subarray(i, i + 0x8000));
  return btoa(s);
}
function bench(frames: number): number[] {
  const px = new Uint8Array(4);
  const times: number[] = [];
  illSel.value = "daylight";
  for (let i = 0; i < frames; i++) {
    const t0 = performance.now();
    cct.value = String(3000 + (i % 40) * 100);
    cct.dispatchEvent(new Event("input"));
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px); // waits for the frame
    times.push(performance.now() - t0);
  }
  return times;
}
(window as unknown as { specgraph: unknown }).specgraph = {
  ready: true,
  meta: { width: W, height: H, channels: N, cols: C },
  state: () => ({ ...state, illuminant: meta.illuminants[state.ill].spec, profile: meta.profiles[state.profile].id }),
  readPixels,
  probe,
  bench,
};
document.body.dataset.ready = "1";
