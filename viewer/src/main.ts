// specgraph view: the bands as float textures, one 3×C matrix per illuminant from Rust, and a
// shader that does matrix → gamut → 8-bit code exactly as nodes/src/display/encode.rs does
// (the code is the count of the transfer curve's decision thresholds at or below the clipped
// linear value, so the shader needs no transfer formula and matches the Rust kernel's codes).
import { applyF32, applyF64, ciede2000, code, exposed, fromBase64, halfToFloat, heatIndex, heatScale, lab, uvPrime, type Meta } from "./plan";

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
uniform highp sampler2D uHeat;
// Four 3 × C maps, 3 × LAYERS vec4 each: display RGB under A, under B, XYZ under A, under B.
uniform vec4 uMat[${12 * LAYERS}];
uniform int uH; uniform int uPreserve; uniform int uOog; uniform int uAB; uniform float uSplit; uniform vec3 uLum;
// uMode 0: the image (A, or the A|B wipe when uAB); 1: the ΔE00 heat map of A vs B;
// 2: the raw ΔE00 in .r (read back from a float target by the tests).
uniform int uMode; uniform float uDEMax; uniform vec3 uWA; uniform vec3 uWB;
out vec4 o;
vec4 T[${LAYERS}];
vec3 map(int m) {
  vec3 acc = vec3(0);
  for (int l = 0; l < ${LAYERS}; l++)
    for (int r = 0; r < 3; r++) acc[r] += dot(uMat[(m * 3 + r) * ${LAYERS} + l], T[l]);
  return acc;
}
// CIELAB (CIE 015:2018 §8.2.1), as plan.ts lab() and nodes/src/colour/lab.rs.
float labf(float t) { const float d = 6.0 / 29.0; return t > d * d * d ? pow(t, 1.0 / 3.0) : t / (3.0 * d * d) + 4.0 / 29.0; }
vec3 lab(vec3 xyz, vec3 n) { vec3 f = vec3(labf(xyz.x / n.x), labf(xyz.y / n.y), labf(xyz.z / n.z)); return vec3(116.0 * f.y - 16.0, 500.0 * (f.x - f.y), 200.0 * (f.y - f.z)); }
// DE2000: CIEDE2000, Sharma, Wu & Dalal (2005) eq. 1–21, line for line as plan.ts
// ciede2000() (which vitest checks against their Table 1); powers by multiplication, since
// GLSL's pow is undefined for a negative or zero base.
float p7(float c) { float c2 = c * c; return c2 * c2 * c2 * c; }
float hue(float b, float a) { if (b == 0.0 && a == 0.0) return 0.0; float h = degrees(atan(b, a)); return h < 0.0 ? h + 360.0 : h; }
float de2000(vec3 l1, vec3 l2) {
  const float k = 6103515625.0; // 25^7
  float cb = (length(l1.yz) + length(l2.yz)) * 0.5;
  float g = 0.5 * (1.0 - sqrt(p7(cb) / (p7(cb) + k)));
  float a1 = (1.0 + g) * l1.y, a2 = (1.0 + g) * l2.y;
  float c1 = length(vec2(a1, l1.z)), c2 = length(vec2(a2, l2.z));
  float h1 = hue(l1.z, a1), h2 = hue(l2.z, a2);
  float dl = l2.x - l1.x, dc = c2 - c1, dh = 0.0;
  if (c1 * c2 != 0.0) { dh = h2 - h1; if (dh > 180.0) dh -= 360.0; else if (dh < -180.0) dh += 360.0; }
  float dH = 2.0 * sqrt(c1 * c2) * sin(radians(dh * 0.5));
  float lb = (l1.x + l2.x) * 0.5, cbp = (c1 + c2) * 0.5, hb;
  if (c1 * c2 == 0.0) hb = h1 + h2;
  else if (abs(h1 - h2) <= 180.0) hb = (h1 + h2) * 0.5;
  else if (h1 + h2 < 360.0) hb = (h1 + h2 + 360.0) * 0.5;
  else hb = (h1 + h2 - 360.0) * 0.5;
  float t = 1.0 - 0.17 * cos(radians(hb - 30.0)) + 0.24 * cos(radians(2.0 * hb)) + 0.32 * cos(radians(3.0 * hb + 6.0)) - 0.20 * cos(radians(4.0 * hb - 63.0));
  float e = (hb - 275.0) / 25.0;
  float dth = 30.0 * exp(-e * e);
  float rc = 2.0 * sqrt(p7(cbp) / (p7(cbp) + k));
  float l50 = (lb - 50.0) * (lb - 50.0);
  float sl = 1.0 + 0.015 * l50 / sqrt(20.0 + l50), sc = 1.0 + 0.045 * cbp, sh = 1.0 + 0.015 * cbp * t;
  float rt = -sin(radians(2.0 * dth)) * rc;
  float x = dl / sl, y = dc / sc, z = dH / sh;
  return sqrt(max(x * x + y * y + z * z + rt * y * z, 0.0));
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
  for (int l = 0; l < ${LAYERS}; l++) T[l] = texelFetch(uBands, ivec3(px, l), 0);
  if (uMode != 0) {
    float de = de2000(lab(map(2), uWA), lab(map(3), uWB));
    if (uMode == 2) { o = vec4(de, 0.0, 0.0, 1.0); return; }
    // heatIndex of plan.ts: round(255 ΔE / max), clamped, NaN → 0.
    float k = de >= 0.0 ? min(floor(de / uDEMax * 255.0 + 0.5), 255.0) : 0.0;
    o = vec4(texelFetch(uHeat, ivec2(int(k), 0), 0).rgb, 1.0);
    return;
  }
  bool b = uAB == 1 && gl_FragCoord.x >= uSplit;
  vec3 c = map(b ? 1 : 0);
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
gl.uniform1i(U("uHeat"), 2);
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

// The heat map's colour scale (plan.ts heatScale): a 256 × 1 RGBA8 texture.
{
  gl.activeTexture(gl.TEXTURE2);
  gl.bindTexture(gl.TEXTURE_2D, gl.createTexture());
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, 256, 1, 0, gl.RGBA, gl.UNSIGNED_BYTE, heatScale());
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  gl.activeTexture(gl.TEXTURE0);
}

// --- state and controls
type Mode = "wipe" | "deltae";
const state = {
  ill: 0,
  illB: 0,
  profile: 0,
  exposure: 0,
  oog: false,
  ab: false,
  mode: "wipe" as Mode,
  deMax: 10,
  split: W / 2,
  probe: null as null | [number, number],
};
const illSel = $<HTMLSelectElement>("illuminant");
const illBSel = $<HTMLSelectElement>("illuminantB");
const cct = $<HTMLInputElement>("cct");
const cctv = $<HTMLSpanElement>("cctv");
const expo = $<HTMLInputElement>("exposure");
const profSel = $<HTMLSelectElement>("profile");
const modeSel = $<HTMLSelectElement>("abmode");
const deMaxSel = $<HTMLSelectElement>("demax");
// The named illuminants (shipped CIE tables, then the files the server was started with); the
// CCT ones are on the slider.
const named = meta.illuminants.map((e, i) => [e, i] as const).filter(([e]) => e.kind === "cie" || e.kind === "file");
for (const sel of [illSel, illBSel]) {
  for (const [e, i] of named) sel.add(new Option(e.label, String(i)));
  sel.add(new Option("daylight (CCT slider)", "daylight"));
  sel.add(new Option("blackbody (CCT slider)", "blackbody"));
}
meta.profiles.forEach((p, i) => profSel.add(new Option(p.name, String(i))));
const find = (spec: string) => meta.illuminants.findIndex((e) => e.spec.toLowerCase() === spec.toLowerCase());
const byCct = (kind: string, t: number) => meta.illuminants.findIndex((e) => e.kind === kind && e.cct === t);
const chosen = (v: string) => (v === "daylight" || v === "blackbody" ? byCct(v, Number(cct.value)) : Number(v));

function fromControls() {
  state.ill = chosen(illSel.value);
  state.illB = chosen(illBSel.value);
  cctv.textContent = `${cct.value} K`;
  state.exposure = Number(expo.value) || 0;
  const pi = Number(profSel.value);
  if (pi !== state.profile) uploadThresholds(pi);
  state.profile = pi;
  state.oog = $<HTMLInputElement>("oog").checked;
  state.ab = $<HTMLInputElement>("ab").checked;
  state.mode = modeSel.value as Mode;
  state.deMax = Number(deMaxSel.value) || 10;
  $("legend").style.visibility = state.ab && state.mode === "deltae" ? "visible" : "hidden";
  draw();
}
for (const el of [illSel, illBSel, profSel, modeSel, deMaxSel, $("oog"), $("ab")]) el.addEventListener("change", fromControls);
for (const el of [cct, expo]) el.addEventListener("input", fromControls);

const matrixOf = (i: number) => exposed(meta.illuminants[i].rgb[state.profile], state.exposure);
// The four maps of the shader's uMat, each 3 rows × LAYERS vec4 (column k in lane k mod 4).
function setMatrices() {
  const maps = [matrixOf(state.ill), matrixOf(state.illB), Float32Array.from(meta.illuminants[state.ill].xyz), Float32Array.from(meta.illuminants[state.illB].xyz)];
  const v = new Float32Array(12 * LAYERS * 4);
  maps.forEach((m, i) => {
    for (let r = 0; r < 3; r++) for (let k = 0; k < C; k++) v[((i * 3 + r) * LAYERS + (k >> 2)) * 4 + (k & 3)] = m[r * C + k];
  });
  gl.uniform4fv(U("uMat"), v);
}

/** One pass of the shader: mode 0 the image, 1 the heat map, 2 the raw ΔE00. */
function render(mode: number) {
  const enc = meta.profiles[state.profile].encoding;
  setMatrices();
  gl.uniform1i(U("uPreserve"), enc.gamut === "PreserveHue" ? 1 : 0);
  gl.uniform3fv(U("uLum"), enc.luminance);
  gl.uniform1i(U("uOog"), state.oog ? 1 : 0);
  gl.uniform1i(U("uAB"), state.ab ? 1 : 0);
  gl.uniform1f(U("uSplit"), state.split);
  gl.uniform1i(U("uMode"), mode);
  gl.uniform1f(U("uDEMax"), state.deMax);
  gl.uniform3fv(U("uWA"), meta.illuminants[state.ill].white);
  gl.uniform3fv(U("uWB"), meta.illuminants[state.illB].white);
  gl.viewport(0, 0, W, H);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
}

function draw() {
  render(state.ab && state.mode === "deltae" ? 1 : 0);
  showProbe();
}

/** The shader's own ΔE00 (A vs B) at (x, y), rendered into an RGBA32F target and read back:
 * what the heat map shows, before its colour scale. */
let deTarget: null | { fb: WebGLFramebuffer } = null;
function deltaEMap(x: number, y: number): number {
  if (!deTarget) {
    if (!gl.getExtension("EXT_color_buffer_float")) throw new Error("EXT_color_buffer_float is not available");
    const tex = gl.createTexture();
    gl.activeTexture(gl.TEXTURE3);
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, W, H);
    gl.activeTexture(gl.TEXTURE0);
    const fb = gl.createFramebuffer()!;
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
    deTarget = { fb };
  }
  gl.bindFramebuffer(gl.FRAMEBUFFER, deTarget.fb);
  render(2);
  const px = new Float32Array(4);
  gl.readPixels(x, H - 1 - y, 1, 1, gl.RGBA, gl.FLOAT, px);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  return px[0];
}

// --- the legend of the heat map: the scale itself (plan.ts heatScale) and its ticks.
{
  const lc = $<HTMLCanvasElement>("legend-scale");
  lc.width = 256;
  lc.height = 1;
  const ctx = lc.getContext("2d")!;
  ctx.putImageData(new ImageData(new Uint8ClampedArray(heatScale()), 256, 1), 0, 0);
}
function showLegend() {
  const t = $("legend-ticks");
  t.replaceChildren(...[0, 0.25, 0.5, 0.75, 1].map((f) => {
    const s = document.createElement("span");
    s.textContent = String(+(f * state.deMax).toFixed(2));
    return s;
  }));
}

// --- the u′v′ diagram (CIE 1976 UCS), drawn in u′v′ units: an SVG whose viewBox is the
// u′v′ plane with v′ up (y = −v′), so a circle's (cx, −cy) is its plotted u′v′.
const SVG = "http://www.w3.org/2000/svg";
const svg = $<HTMLElement>("uv") as unknown as SVGSVGElement;
function svgEl(name: string, attrs: Record<string, string | number>, parent: Element = svg) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
  parent.appendChild(e);
  return e;
}
{
  svg.setAttribute("viewBox", "-0.06 -0.62 0.72 0.64");
  const grid = svgEl("g", { class: "grid" });
  for (let t = 0; t <= 0.6 + 1e-9; t += 0.1) {
    svgEl("line", { x1: t, y1: 0, x2: t, y2: -0.6 }, grid);
    svgEl("line", { x1: 0, y1: -t, x2: 0.6, y2: -t }, grid);
  }
  const pts = meta.locus.map(([, u, v]) => `${u},${-v}`);
  // The spectral locus, closed by the purple line.
  svgEl("polygon", { id: "uv-locus", points: pts.join(" "), class: "locus" });
  for (const [l, u, v] of meta.locus) {
    if (![460, 480, 500, 520, 540, 560, 580, 600, 620].includes(l)) continue;
    svgEl("circle", { cx: u, cy: -v, r: 0.004, class: "tick" });
    // Left of the blue side, above the green top, right of the red side.
    const [dx, dy, anchor] = l <= 500 ? [-0.012, 0.006, "end"] : l <= 560 ? [0, -0.012, "middle"] : [0.012, 0.0, "start"];
    const t = svgEl("text", { x: u + dx, y: -v + dy, class: "label", "text-anchor": anchor });
    t.textContent = String(l);
  }
  svgEl("text", { x: 0.0, y: 0.015, class: "label" }).textContent = `u′v′ (${meta.observer})`;
}
const whiteA = svgEl("circle", { id: "uv-white", r: 0.007, class: "white" });
const whiteB = svgEl("circle", { id: "uv-white-b", r: 0.007, class: "white b" });
const dotA = svgEl("circle", { id: "uv-probe", r: 0.008, class: "probe" });
const dotB = svgEl("circle", { id: "uv-probe-b", r: 0.008, class: "probe b" });
function place(e: Element, uv: [number, number] | null) {
  e.setAttribute("visibility", uv ? "visible" : "hidden");
  if (!uv) return;
  e.setAttribute("cx", String(uv[0]));
  e.setAttribute("cy", String(-uv[1]));
}

// --- the probe: XYZ (Rust's XYZ map, f64), CIELAB against the illuminant's white, display
// codes; with A/B, B's too and ΔE00 between the two (each side's CIELAB against its own white).
function probe(x: number, y: number) {
  const b = bands.subarray((y * W + x) * N, (y * W + x + 1) * N);
  const side = (i: number) => {
    const e = meta.illuminants[i];
    const xyz = applyF64(e.xyz, C, b);
    return { illuminant: e.spec, xyz, lab: lab(xyz, e.white), uv: uvPrime(xyz), white_uv: uvPrime(e.white) };
  };
  const a = side(state.ill);
  const bb = side(state.illB);
  const p = meta.profiles[state.profile];
  const lin = applyF32(matrixOf(state.ill), C, b);
  const rgb = lin.map((v, c) => code(p.thresholds[c], v));
  return { x, y, ...a, linear: lin, rgb, b: bb, delta_e: ciede2000(a.lab, bb.lab) };
}
function showProbe() {
  showLegend();
  const ab = state.ab;
  place(whiteA, uvPrime(meta.illuminants[state.ill].white));
  place(whiteB, ab ? uvPrime(meta.illuminants[state.illB].white) : null);
  if (!state.probe) {
    place(dotA, null);
    place(dotB, null);
    return;
  }
  const r = probe(...state.probe);
  place(dotA, r.uv);
  place(dotB, ab ? r.b.uv : null);
  const f = (a: number[], d: number) => a.map((v) => v.toFixed(d)).join(", ");
  let text = `(${r.x}, ${r.y}) under ${r.illuminant}: XYZ ${f(r.xyz, 4)}  L*a*b* ${f(r.lab, 2)}  u′v′ ${f(r.uv, 4)}  ${meta.profiles[state.profile].name} ${r.rgb.join(", ")}`;
  if (ab) text += `\nunder ${r.b.illuminant}: XYZ ${f(r.b.xyz, 4)}  L*a*b* ${f(r.b.lab, 2)}  u′v′ ${f(r.b.uv, 4)}  ΔE00 A vs B ${r.delta_e.toFixed(3)}`;
  $("probe").textContent = text;
}
canvas.addEventListener("click", (ev) => {
  const rect = canvas.getBoundingClientRect();
  const x = Math.floor(((ev.clientX - rect.left) / rect.width) * W);
  const y = Math.floor(((ev.clientY - rect.top) / rect.height) * H);
  if (state.ab && ev.shiftKey) state.split = x;
  state.probe = [Math.min(W - 1, Math.max(0, x)), Math.min(H - 1, Math.max(0, y))];
  draw();
});

// Keyboard: arrows step the illuminant (or the CCT on the slider), e/E exposure, a A/B,
// d the A/B view (wipe ↔ ΔE00 heat map).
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
  } else if (ev.key === "d") {
    modeSel.value = modeSel.value === "deltae" ? "wipe" : "deltae";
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

// For tests and the benchmark: the canvas's codes (RGB, rows top to bottom), the probe, the
// shader's ΔE00, the plotted u′v′ points, and the time from a slider change to pixels.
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
/** The diagram as drawn: each marker's (cx, −cy), i.e. its plotted u′v′, or null if hidden. */
function diagram() {
  const at = (e: Element) => (e.getAttribute("visibility") === "hidden" ? null : [Number(e.getAttribute("cx")), -Number(e.getAttribute("cy"))]);
  const locus = (svg.querySelector("#uv-locus")?.getAttribute("points") ?? "").trim().split(/\s+/).length;
  return { probe: at(dotA), probe_b: at(dotB), white: at(whiteA), white_b: at(whiteB), locus };
}
/** Slider change → frame done (`frames` changes from CCT step `start`): set the CCT, dispatch the input event (the page redraws), and
 * read one pixel back (readPixels waits for the draw to finish). */
function bench(frames: number, start = 0): number[] {
  const px = new Uint8Array(4);
  const times: number[] = [];
  illSel.value = "daylight";
  for (let i = 0; i < frames; i++) {
    const t0 = performance.now();
    cct.value = String(3000 + ((start + i) % 40) * 100);
    cct.dispatchEvent(new Event("input"));
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    times.push(performance.now() - t0);
  }
  return times;
}
(window as unknown as { specgraph: unknown }).specgraph = {
  ready: true,
  meta: { width: W, height: H, channels: N, cols: C },
  state: () => ({ ...state, illuminant: meta.illuminants[state.ill].spec, illuminantB: meta.illuminants[state.illB].spec, profile: meta.profiles[state.profile].id }),
  readPixels,
  probe,
  deltaEMap,
  heatIndex: (de: number) => heatIndex(de, state.deMax),
  heatScale: () => Array.from(heatScale()),
  diagram,
  bench,
};
document.body.dataset.ready = "1";
