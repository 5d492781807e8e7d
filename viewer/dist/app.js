function e(e,t){let n=2**t;return Float32Array.from(e,e=>t===0?e:e*n)}function t(e,t,n){let r=Math.fround,i=[0,0,0];for(let a=0;a<3;a++){let o=0;for(let i=0;i<t;i++){let s=i<n.length?n[i]:1;o=r(o+r(e[a*t+i]*s))}i[a]=o}return i}function n(e,t,n){let r=[0,0,0];for(let i=0;i<3;i++){let a=0;for(let r=0;r<t;r++)a+=e[i*t+r]*(r<n.length?n[r]:1);r[i]=a}return r}function r(e,t){let n=t>=0?Math.min(t,1):0,r=0,i=e.length;for(;r<i;){let t=r+i>>1;n>=e[t]?r=t+1:i=t}return r}function i(e,t){let n=6/29,r=e=>e>n*n*n?Math.cbrt(e):e/(3*n*n)+4/29,[i,a,o]=[r(e[0]/t[0]),r(e[1]/t[1]),r(e[2]/t[2])];return[116*a-16,500*(i-a),200*(a-o)]}function a(e){let t=e[0]+15*e[1]+3*e[2];return t>0?[4*e[0]/t,9*e[1]/t]:[0,0]}function o(e,t){let[n,r,i]=e,[a,o,s]=t,c=Math.PI/180,l=e=>e**7,u=l(25),d=(Math.hypot(r,i)+Math.hypot(o,s))/2,f=.5*(1-Math.sqrt(l(d)/(l(d)+u))),p=(1+f)*r,m=(1+f)*o,h=Math.hypot(p,i),g=Math.hypot(m,s),_=(e,t)=>{if(e===0&&t===0)return 0;let n=Math.atan2(e,t)/c;return n<0?n+360:n},v=_(i,p),y=_(s,m),b=a-n,x=g-h,S=0;h*g!==0&&(S=y-v,S>180?S-=360:S<-180&&(S+=360));let C=2*Math.sqrt(h*g)*Math.sin(S*c/2),w=(n+a)/2,T=(h+g)/2,E;E=h*g===0?v+y:Math.abs(v-y)<=180?(v+y)/2:v+y<360?(v+y+360)/2:(v+y-360)/2;let D=1-.17*Math.cos((E-30)*c)+.24*Math.cos(2*E*c)+.32*Math.cos((3*E+6)*c)-.2*Math.cos((4*E-63)*c),O=30*Math.exp(-(((E-275)/25)**2)),k=2*Math.sqrt(l(T)/(l(T)+u)),A=(w-50)*(w-50),j=1+.015*A/Math.sqrt(20+A),M=1+.045*T,N=1+.015*T*D,P=-Math.sin(2*O*c)*k,[F,I,L]=[b/j,x/M,C/N];return Math.sqrt(Math.max(0,F*F+I*I+L*L+P*I*L))}function s(){let e=[[68,1,84],[59,82,139],[33,145,140],[94,201,98],[253,231,37]],t=new Uint8Array(1024);for(let n=0;n<256;n++){let r=n/255*(e.length-1),i=Math.min(e.length-2,Math.floor(r)),a=r-i;for(let r=0;r<3;r++)t[n*4+r]=Math.round(e[i][r]+a*(e[i+1][r]-e[i][r]));t[n*4+3]=255}return t}function c(e,t){let n=Math.round(e/t*255);return n>=0?Math.min(n,255):0}function l(e){let t=e&32768?-1:1,n=e>>10&31,r=e&1023;return n===0?t*r*2**-24:n===31?r?NaN:t*(1/0):t*(1+r/1024)*2**(n-15)}function u(e){let t=atob(e.trim()),n=new Uint8Array(t.length);for(let e=0;e<t.length;e++)n[e]=t.charCodeAt(e);return n}var d=JSON.parse(document.getElementById(`specgraph-meta`).textContent),f=e=>document.getElementById(e),p=f(`view`),m=f(`status`),h=d.upload_width,g=d.upload_height,_=d.channels,v=d.cols,y=Math.ceil(v/4);p.width=h,p.height=g,p.style.width=`${h}px`,p.style.height=`${g}px`,d.downscale>1&&(m.textContent=`preview at 1/${d.downscale} (${d.width}×${d.height} uploaded as ${h}×${g})`);var b=p.getContext(`webgl2`,{preserveDrawingBuffer:!0,antialias:!1,premultipliedAlpha:!1});if(!b)throw Error(`WebGL2 is not available`);async function x(){if(d.format===`f16`){let e=u(document.getElementById(`specgraph-bands`).textContent),t=new Uint16Array(e.buffer,e.byteOffset,e.byteLength/2);return Float32Array.from(t,l)}let e=await fetch(`/api/bands`);return new Float32Array(await e.arrayBuffer())}var S=await x();{let e=b.createTexture();b.bindTexture(b.TEXTURE_2D_ARRAY,e),b.texStorage3D(b.TEXTURE_2D_ARRAY,1,b.RGBA32F,h,g,y);let t=new Float32Array(h*g*4);for(let e=0;e<y;e++){for(let n=0;n<h*g;n++)for(let r=0;r<4;r++){let i=e*4+r;t[n*4+r]=i<_?S[n*_+i]:+(i===_)}b.texSubImage3D(b.TEXTURE_2D_ARRAY,0,0,0,e,h,g,1,b.RGBA,b.FLOAT,t)}for(let e of[b.TEXTURE_MIN_FILTER,b.TEXTURE_MAG_FILTER])b.texParameteri(b.TEXTURE_2D_ARRAY,e,b.NEAREST)}var C=`#version 300 es
void main() { vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)); gl_Position = vec4(p * 2.0 - 1.0, 0, 1); }`,w=`#version 300 es
precision highp float; precision highp int; precision highp sampler2DArray;
uniform sampler2DArray uBands; uniform highp sampler2D uThresh;
uniform highp sampler2D uHeat;
// Four 3 × C maps, 3 × LAYERS vec4 each: display RGB under A, under B, XYZ under A, under B.
uniform vec4 uMat[${12*y}];
uniform int uH; uniform int uPreserve; uniform int uOog; uniform int uAB; uniform float uSplit; uniform vec3 uLum;
// uMode 0: the image (A, or the A|B wipe when uAB); 1: the ΔE00 heat map of A vs B;
// 2: the raw ΔE00 in .r (read back from a float target by the tests).
uniform int uMode; uniform float uDEMax; uniform vec3 uWA; uniform vec3 uWB;
out vec4 o;
vec4 T[${y}];
vec3 map(int m) {
  vec3 acc = vec3(0);
  for (int l = 0; l < ${y}; l++)
    for (int r = 0; r < 3; r++) acc[r] += dot(uMat[(m * 3 + r) * ${y} + l], T[l]);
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
  for (int l = 0; l < ${y}; l++) T[l] = texelFetch(uBands, ivec3(px, l), 0);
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
}`;function T(e,t){let n=b.createShader(e);if(b.shaderSource(n,t),b.compileShader(n),!b.getShaderParameter(n,b.COMPILE_STATUS))throw Error(b.getShaderInfoLog(n)??`shader`);return n}var E=b.createProgram();if(b.attachShader(E,T(b.VERTEX_SHADER,C)),b.attachShader(E,T(b.FRAGMENT_SHADER,w)),b.linkProgram(E),!b.getProgramParameter(E,b.LINK_STATUS))throw Error(b.getProgramInfoLog(E)??`link`);b.useProgram(E);var D=e=>b.getUniformLocation(E,e);b.uniform1i(D(`uBands`),0),b.uniform1i(D(`uThresh`),1),b.uniform1i(D(`uHeat`),2),b.uniform1i(D(`uH`),g),b.bindVertexArray(b.createVertexArray());var O=b.createTexture();function k(e){let t=d.profiles[e].thresholds,n=new Float32Array(765);for(let e=0;e<3;e++)n.set(t[e],e*255);b.activeTexture(b.TEXTURE1),b.bindTexture(b.TEXTURE_2D,O),b.texImage2D(b.TEXTURE_2D,0,b.R32F,255,3,0,b.RED,b.FLOAT,n),b.texParameteri(b.TEXTURE_2D,b.TEXTURE_MIN_FILTER,b.NEAREST),b.texParameteri(b.TEXTURE_2D,b.TEXTURE_MAG_FILTER,b.NEAREST),b.activeTexture(b.TEXTURE0)}b.activeTexture(b.TEXTURE2),b.bindTexture(b.TEXTURE_2D,b.createTexture()),b.texImage2D(b.TEXTURE_2D,0,b.RGBA8,256,1,0,b.RGBA,b.UNSIGNED_BYTE,s()),b.texParameteri(b.TEXTURE_2D,b.TEXTURE_MIN_FILTER,b.NEAREST),b.texParameteri(b.TEXTURE_2D,b.TEXTURE_MAG_FILTER,b.NEAREST),b.activeTexture(b.TEXTURE0);var A={ill:0,illB:0,profile:0,exposure:0,oog:!1,ab:!1,mode:`wipe`,deMax:10,split:h/2,probe:null},j=f(`illuminant`),M=f(`illuminantB`),N=f(`cct`),P=f(`cctv`),F=f(`exposure`),I=f(`profile`),L=f(`abmode`),R=f(`demax`),ee=d.illuminants.map((e,t)=>[e,t]).filter(([e])=>e.kind===`cie`||e.kind===`file`);for(let e of[j,M]){for(let[t,n]of ee)e.add(new Option(t.label,String(n)));e.add(new Option(`daylight (CCT slider)`,`daylight`)),e.add(new Option(`blackbody (CCT slider)`,`blackbody`))}d.profiles.forEach((e,t)=>I.add(new Option(e.name,String(t))));var z=e=>d.illuminants.findIndex(t=>t.spec.toLowerCase()===e.toLowerCase()),te=(e,t)=>d.illuminants.findIndex(n=>n.kind===e&&n.cct===t),B=e=>e===`daylight`||e===`blackbody`?te(e,Number(N.value)):Number(e);function V(){A.ill=B(j.value),A.illB=B(M.value),P.textContent=`${N.value} K`,A.exposure=Number(F.value)||0;let e=Number(I.value);e!==A.profile&&k(e),A.profile=e,A.oog=f(`oog`).checked,A.ab=f(`ab`).checked,A.mode=L.value,A.deMax=Number(R.value)||10,f(`legend`).style.visibility=A.ab&&A.mode===`deltae`?`visible`:`hidden`,W()}for(let e of[j,M,I,L,R,f(`oog`),f(`ab`)])e.addEventListener(`change`,V);for(let e of[N,F])e.addEventListener(`input`,V);var H=t=>e(d.illuminants[t].rgb[A.profile],A.exposure);function ne(){let e=[H(A.ill),H(A.illB),Float32Array.from(d.illuminants[A.ill].xyz),Float32Array.from(d.illuminants[A.illB].xyz)],t=new Float32Array(12*y*4);e.forEach((e,n)=>{for(let r=0;r<3;r++)for(let i=0;i<v;i++)t[((n*3+r)*y+(i>>2))*4+(i&3)]=e[r*v+i]}),b.uniform4fv(D(`uMat`),t)}function U(e){let t=d.profiles[A.profile].encoding;ne(),b.uniform1i(D(`uPreserve`),+(t.gamut===`PreserveHue`)),b.uniform3fv(D(`uLum`),t.luminance),b.uniform1i(D(`uOog`),+!!A.oog),b.uniform1i(D(`uAB`),+!!A.ab),b.uniform1f(D(`uSplit`),A.split),b.uniform1i(D(`uMode`),e),b.uniform1f(D(`uDEMax`),A.deMax),b.uniform3fv(D(`uWA`),d.illuminants[A.ill].white),b.uniform3fv(D(`uWB`),d.illuminants[A.illB].white),b.viewport(0,0,h,g),b.drawArrays(b.TRIANGLES,0,3)}function W(){U(A.ab&&A.mode===`deltae`?1:0),oe()}var G=null;function re(e,t){if(!G){if(!b.getExtension(`EXT_color_buffer_float`))throw Error(`EXT_color_buffer_float is not available`);let e=b.createTexture();b.activeTexture(b.TEXTURE3),b.bindTexture(b.TEXTURE_2D,e),b.texStorage2D(b.TEXTURE_2D,1,b.RGBA32F,h,g),b.activeTexture(b.TEXTURE0);let t=b.createFramebuffer();b.bindFramebuffer(b.FRAMEBUFFER,t),b.framebufferTexture2D(b.FRAMEBUFFER,b.COLOR_ATTACHMENT0,b.TEXTURE_2D,e,0),G={fb:t}}b.bindFramebuffer(b.FRAMEBUFFER,G.fb),U(2);let n=new Float32Array(4);return b.readPixels(e,g-1-t,1,1,b.RGBA,b.FLOAT,n),b.bindFramebuffer(b.FRAMEBUFFER,null),n[0]}{let e=f(`legend-scale`);e.width=256,e.height=1,e.getContext(`2d`).putImageData(new ImageData(new Uint8ClampedArray(s()),256,1),0,0)}function ie(){f(`legend-ticks`).replaceChildren(...[0,.25,.5,.75,1].map(e=>{let t=document.createElement(`span`);return t.textContent=String(+(e*A.deMax).toFixed(2)),t}))}var ae=`http://www.w3.org/2000/svg`,K=f(`uv`);function q(e,t,n=K){let r=document.createElementNS(ae,e);for(let[e,n]of Object.entries(t))r.setAttribute(e,String(n));return n.appendChild(r),r}{K.setAttribute(`viewBox`,`-0.06 -0.62 0.72 0.64`);let e=q(`g`,{class:`grid`});for(let t=0;t<=.6+1e-9;t+=.1)q(`line`,{x1:t,y1:0,x2:t,y2:-.6},e),q(`line`,{x1:0,y1:-t,x2:.6,y2:-t},e);q(`polygon`,{id:`uv-locus`,points:d.locus.map(([,e,t])=>`${e},${-t}`).join(` `),class:`locus`});for(let[e,t,n]of d.locus){if(![460,480,500,520,540,560,580,600,620].includes(e))continue;q(`circle`,{cx:t,cy:-n,r:.004,class:`tick`});let[r,i,a]=e<=500?[-.012,.006,`end`]:e<=560?[0,-.012,`middle`]:[.012,0,`start`],o=q(`text`,{x:t+r,y:-n+i,class:`label`,"text-anchor":a});o.textContent=String(e)}q(`text`,{x:0,y:.015,class:`label`}).textContent=`u′v′ (${d.observer})`}var J=q(`circle`,{id:`uv-white`,r:.007,class:`white`}),Y=q(`circle`,{id:`uv-white-b`,r:.007,class:`white b`}),X=q(`circle`,{id:`uv-probe`,r:.008,class:`probe`}),Z=q(`circle`,{id:`uv-probe-b`,r:.008,class:`probe b`});function Q(e,t){e.setAttribute(`visibility`,t?`visible`:`hidden`),t&&(e.setAttribute(`cx`,String(t[0])),e.setAttribute(`cy`,String(-t[1])))}function $(e,s){let c=S.subarray((s*h+e)*_,(s*h+e+1)*_),l=e=>{let t=d.illuminants[e],r=n(t.xyz,v,c);return{illuminant:t.spec,xyz:r,lab:i(r,t.white),uv:a(r),white_uv:a(t.white)}},u=l(A.ill),f=l(A.illB),p=d.profiles[A.profile],m=t(H(A.ill),v,c),g=m.map((e,t)=>r(p.thresholds[t],e));return{x:e,y:s,...u,linear:m,rgb:g,b:f,delta_e:o(u.lab,f.lab)}}function oe(){ie();let e=A.ab;if(Q(J,a(d.illuminants[A.ill].white)),Q(Y,e?a(d.illuminants[A.illB].white):null),!A.probe){Q(X,null),Q(Z,null);return}let t=$(...A.probe);Q(X,t.uv),Q(Z,e?t.b.uv:null);let n=(e,t)=>e.map(e=>e.toFixed(t)).join(`, `),r=`(${t.x}, ${t.y}) under ${t.illuminant}: XYZ ${n(t.xyz,4)}  L*a*b* ${n(t.lab,2)}  u′v′ ${n(t.uv,4)}  ${d.profiles[A.profile].name} ${t.rgb.join(`, `)}`;e&&(r+=`
under ${t.b.illuminant}: XYZ ${n(t.b.xyz,4)}  L*a*b* ${n(t.b.lab,2)}  u′v′ ${n(t.b.uv,4)}  ΔE00 A vs B ${t.delta_e.toFixed(3)}`),f(`probe`).textContent=r}p.addEventListener(`click`,e=>{let t=p.getBoundingClientRect(),n=Math.floor((e.clientX-t.left)/t.width*h),r=Math.floor((e.clientY-t.top)/t.height*g);A.ab&&e.shiftKey&&(A.split=n),A.probe=[Math.min(h-1,Math.max(0,n)),Math.min(g-1,Math.max(0,r))],W()}),window.addEventListener(`keydown`,e=>{if(!(e.target instanceof HTMLInputElement||e.target instanceof HTMLSelectElement)){if(e.key===`ArrowRight`||e.key===`ArrowLeft`){let t=e.key===`ArrowRight`?1:-1;j.value===`daylight`||j.value===`blackbody`?N.value=String(Number(N.value)+t*100):j.selectedIndex=Math.min(j.options.length-1,Math.max(0,j.selectedIndex+t))}else if(e.key===`e`||e.key===`E`)F.value=String((Number(F.value)||0)+(e.key===`e`?-.5:.5));else if(e.key===`a`)f(`ab`).checked=!f(`ab`).checked;else if(e.key===`d`)L.value=L.value===`deltae`?`wipe`:`deltae`;else return;V()}}),f(`save`).addEventListener(`click`,()=>{let e=d.illuminants[A.ill],t=document.createElement(`a`);t.download=`relit_${e.spec.replace(`:`,`_`)}.png`,d.server?(t.href=`/api/png?${new URLSearchParams({illuminant:e.spec,display:d.profiles[A.profile].id,exposure:String(A.exposure)})}`,t.click()):p.toBlob(e=>{e&&(t.href=URL.createObjectURL(e),t.click())},`image/png`)}),j.value=String(z(d.defaults[0])),M.value=String(z(`A`)>=0?z(`A`):z(d.defaults[0])),I.value=String(d.profiles.findIndex(e=>e.id===d.defaults[1])),A.profile=-1,V();function se(){let e=new Uint8Array(h*g*4);b.readPixels(0,0,h,g,b.RGBA,b.UNSIGNED_BYTE,e);let t=new Uint8Array(h*g*3);for(let n=0;n<g;n++)for(let r=0;r<h;r++)for(let i=0;i<3;i++)t[(n*h+r)*3+i]=e[((g-1-n)*h+r)*4+i];let n=``;for(let e=0;e<t.length;e+=32768)n+=String.fromCharCode(...t.subarray(e,e+32768));return btoa(n)}function ce(){let e=e=>e.getAttribute(`visibility`)===`hidden`?null:[Number(e.getAttribute(`cx`)),-Number(e.getAttribute(`cy`))],t=(K.querySelector(`#uv-locus`)?.getAttribute(`points`)??``).trim().split(/\s+/).length;return{probe:e(X),probe_b:e(Z),white:e(J),white_b:e(Y),locus:t}}function le(e,t=0){let n=new Uint8Array(4),r=[];j.value=`daylight`;for(let i=0;i<e;i++){let e=performance.now();N.value=String(3e3+(t+i)%40*100),N.dispatchEvent(new Event(`input`)),b.readPixels(0,0,1,1,b.RGBA,b.UNSIGNED_BYTE,n),r.push(performance.now()-e)}return r}window.specgraph={ready:!0,meta:{width:h,height:g,channels:_,cols:v},state:()=>({...A,illuminant:d.illuminants[A.ill].spec,illuminantB:d.illuminants[A.illB].spec,profile:d.profiles[A.profile].id}),readPixels:se,probe:$,deltaEMap:re,heatIndex:e=>c(e,A.deMax),heatScale:()=>Array.from(s()),diagram:ce,bench:le},document.body.dataset.ready=`1`;