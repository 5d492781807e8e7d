#!/usr/bin/env python3
"""The peer renderer of issue 5: the standard scene in Mitsuba 3 (benchmark only).

    python3 bench/mitsuba_trace.py CONFIG.json

Called by `cargo run --release -p specgraph-bench -- trace`, which writes CONFIG.json, the mesh
(OBJ, from `write_standard_mesh_obj`) and the environments (EXR, `write_environment_exr`), and
compares the figures this prints (one JSON object on the last line of stdout) with specgraph's,
measured in the same run.

Mitsuba is never a test or runtime dependency of specgraph. This script installs it on first use
into bench/.venv (pip `mitsuba`, `numpy`); its LLVM variants need an LLVM shared library, which
it installs from Debian (`apt-get install -y libllvm19`) when none is found, and points Dr.Jit at
it with DRJIT_LIBLLVM_PATH. If any of that fails, it exits with status 3 and a message saying
what is missing.

Matching specgraph's conventions (nodes/render/src/standard_scene.rs, integrator.rs):
- camera: `perspective`, `fov_axis = "y"` (specgraph's `vfov_deg` is vertical), `look_at`;
  film `hdrfilm` with a **box** reconstruction filter (specgraph splats each sample into its own
  pixel; Mitsuba's default is a Gaussian);
- depth: Mitsuba's `max_depth` counts path segments, specgraph's surface bounces: ours + 1;
  `rr_depth` = 4 (specgraph starts Russian roulette after 3 bounces);
- environment: `envmap` with the same equirectangular mapping (u = atan2(x, −z)/2π, v = acos y/π,
  row 0 = +Y). In spectral variants Mitsuba upsamples its RGB texels to spectra and multiplies
  them by D65 normalised so an RGB white emitter renders as RGB white: with a grey environment
  and grey albedo the upsampled spectra are flat, so its output RGB is directly comparable with
  specgraph's flat-light reflectance image F;
- materials: `diffuse` (the agreement test), `roughplastic` (`alpha` = our GGX α, `int_ior` =
  1.5, `nonlinear = false`) for the glossy paint of the speed test; Mitsuba's plastic diffuse term
  is normalised differently from specgraph's coat, which changes the image, not the cost.

Speed and time to equal relMSE are not measured here (issue 25: single renders timed apart
are not a ratio): `mitsuba_worker.py` serves the paired rounds of `trace-peer`.

Relighting (cost per illuminant): Mitsuba re-renders the scene once per illuminant. Its
`envmap` only reads RGB, so an illuminant is applied as the RGB of E(λ) relative to D65 scaling
the environment's texels (updated through `mi.traverse`, so the LLVM kernel is not recompiled).
"""

import json
import os
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")
VENV_PY = os.path.join(VENV, "bin", "python")
EXIT_UNAVAILABLE = 3


def fail(msg):
    print(f"mitsuba_trace.py: {msg}", file=sys.stderr)
    sys.exit(EXIT_UNAVAILABLE)


def find_libllvm():
    """A libLLVM shared library Dr.Jit can load (newest first), or None."""
    import glob

    cands = []
    for pattern in ("/usr/lib/x86_64-linux-gnu/libLLVM*.so*", "/usr/lib/llvm-*/lib/libLLVM*.so*",
                    "/usr/lib/aarch64-linux-gnu/libLLVM*.so*"):
        cands += glob.glob(pattern)

    def version(p):
        digits = "".join(c if c.isdigit() or c == "." else " " for c in os.path.basename(p)).split()
        try:
            return tuple(int(x) for x in digits[0].split(".") if x)
        except (IndexError, ValueError):
            return (0,)

    cands.sort(key=version, reverse=True)
    return cands[0] if cands else None


def ensure_environment():
    """Install Mitsuba into bench/.venv and re-run this script there (once)."""
    if os.environ.get("SPECGRAPH_MITSUBA_READY") == "1":
        return
    if not os.path.exists(VENV_PY):
        print("mitsuba_trace.py: creating bench/.venv and installing mitsuba (once)", file=sys.stderr)
        r = subprocess.run([sys.executable, "-m", "venv", VENV])
        if r.returncode != 0:
            fail("cannot create the virtual environment bench/.venv (python3 -m venv failed)")
    r = subprocess.run([VENV_PY, "-c", "import mitsuba, numpy"], capture_output=True)
    if r.returncode != 0:
        r = subprocess.run([VENV_PY, "-m", "pip", "install", "-q", "mitsuba", "numpy"])
        if r.returncode != 0:
            fail("`pip install mitsuba numpy` failed: no wheel for this platform, or no access to PyPI")
    lib = os.environ.get("DRJIT_LIBLLVM_PATH") or find_libllvm()
    if lib is None and shutil.which("apt-get"):
        print("mitsuba_trace.py: installing libllvm19 for Mitsuba's LLVM variants", file=sys.stderr)
        subprocess.run(["apt-get", "install", "-y", "-q", "libllvm19"], capture_output=True)
        lib = find_libllvm()
    env = dict(os.environ, SPECGRAPH_MITSUBA_READY="1")
    if lib:
        env["DRJIT_LIBLLVM_PATH"] = lib
    os.execve(VENV_PY, [VENV_PY, os.path.abspath(__file__)] + sys.argv[1:], env)


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    ensure_environment()
    import numpy as np
    import mitsuba as mi

    with open(sys.argv[1]) as f:
        cfg = json.load(f)
    w, h, spp = cfg["width"], cfg["height"], cfg["spp"]
    depth = cfg["max_depth"] + 1
    cam = cfg["camera"]
    out_dir = cfg["out_dir"]
    result = {"mitsuba_version": mi.__version__, "variants": {}}

    def scene_dict(env_path, bsdf, spp_):
        return {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": depth, "rr_depth": cfg["rr_depth"]},
            "sensor": {
                "type": "perspective",
                "fov": cam["vfov_deg"],
                "fov_axis": "y",
                "to_world": mi.ScalarTransform4f().look_at(
                    origin=cam["look_from"], target=cam["look_at"], up=cam["up"]),
                "sampler": {"type": "independent", "sample_count": spp_},
                "film": {"type": "hdrfilm", "width": w, "height": h, "pixel_format": "rgb",
                         "component_format": "float32", "rfilter": {"type": "box"}},
            },
            "emitter": {"type": "envmap", "filename": env_path},
            "object": {"type": "obj", "filename": cfg["mesh"], "face_normals": False,
                       "bsdf": bsdf},
        }

    def save(img, name):
        a = np.array(img, dtype=np.float32)
        a.tofile(os.path.join(out_dir, name + ".f32"))
        if a.shape[-1] in (1, 3, 4):
            mi.Bitmap(a).write(os.path.join(out_dir, name + ".exr"))
        return a

    cpu = {}

    def timed_render(scene, seed, spp_):
        t, c = time.perf_counter(), time.process_time()
        img = mi.render(scene, spp=spp_, seed=seed)
        a = np.array(img)  # forces evaluation of the whole kernel
        # CPU seconds of every thread of this process (Dr.Jit's and Mitsuba's pools included):
        # on a shared machine it is steadier than wall time.
        cpu["last"] = time.process_time() - c
        return a, time.perf_counter() - t

    paint = cfg["paint_rgb"]
    glossy = {"type": "roughplastic", "distribution": "ggx", "alpha": cfg["roughness"],
              "int_ior": cfg["ior"], "nonlinear": False,
              "diffuse_reflectance": {"type": "rgb", "value": paint}}
    grey = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [cfg["albedo"]] * 3}}

    for variant in cfg["variants"]:
        try:
            mi.set_variant(variant)
        except Exception as e:  # noqa: BLE001 - report any loader failure as "unavailable"
            result["variants"][variant] = {"error": f"cannot load variant: {e}"}
            continue
        r = {}
        vspp = spp if variant.startswith("llvm") else cfg["scalar_spp"]
        # Speed: the standard scene (glossy paint on the synthetic sky).
        scene = mi.load_dict(scene_dict(cfg["env_rgb"], glossy, vspp))
        img, first = timed_render(scene, 0, vspp)
        r["first_render_s"] = first
        if variant.startswith("llvm"):
            # Steady state: the kernel is compiled (JIT) on the first render; time a second one.
            img, secs = timed_render(scene, 1, vspp)
        else:
            secs = first
        r["render_s"] = secs
        r["render_cpu_s"] = cpu["last"]
        r["samples_per_cpu_second"] = w * h * vspp / cpu["last"]
        import drjit as dr
        r["threads"] = dr.thread_count()
        r["spp"] = vspp
        r["samples_per_second"] = w * h * vspp / secs
        save(img, f"{variant}_standard")
        # Agreement: grey environment, grey Lambertian albedo.
        if cfg.get("agreement", True):
            scene = mi.load_dict(scene_dict(cfg["env_grey"], grey, cfg["agree_spp"]))
            img, _ = timed_render(scene, 2, cfg["agree_spp"])
            save(img, f"{variant}_agree")
            r["agree_image"] = os.path.join(out_dir, f"{variant}_agree.f32")
        # Cost per illuminant: one full re-render per illuminant.
        if variant in cfg.get("relight_variants", []):
            scene = mi.load_dict(scene_dict(cfg["env_rgb"], glossy, vspp))
            params = mi.traverse(scene)
            key = next((k for k in params.keys() if k.startswith("emitter") and k.endswith(".data")),
                       None)
            if key is None:
                fail(f"no envmap data parameter among {list(params.keys())}")
            base = np.array(params[key])
            timed_render(scene, 3, vspp)  # warm-up (JIT) excluded
            total = 0.0
            for i, rgb in enumerate(cfg["illuminant_rgb"]):
                t = time.perf_counter()
                scaled = base.copy()
                scaled[..., :3] *= np.array(rgb, dtype=np.float32)
                params[key] = mi.TensorXf(scaled)
                params.update()
                a = np.array(mi.render(scene, spp=vspp, seed=10 + i))
                codes = (np.clip(a, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)
                total += time.perf_counter() - t
                del codes
            r["relight_total_s"] = total
            r["relight_count"] = len(cfg["illuminant_rgb"])
        result["variants"][variant] = r
    print(json.dumps(result))


if __name__ == "__main__":
    main()
