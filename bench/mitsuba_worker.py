#!/usr/bin/env python3
"""Mitsuba 3 as a persistent render worker for `specgraph-bench trace-peer` (benchmark only).

    python3 bench/mitsuba_worker.py

The benchmark starts it once and alternates jobs between it and specgraph's in-process tracer,
so Python's start-up, the scene loads and Dr.Jit's kernel compiles are all outside the timed
renders. Requests (one JSON object per line on stdin; replies one per line on stdout, see
`peer_venv.serve`):

- `setup`: the scene (mesh OBJ, RGB environment EXR, camera, paint, depth, the `specfilm`
  bands, thread count) → `{"mitsuba_version", "threads"}`;
- `load`: one scene per (name, width, height, sampler, spp), then a warm-up render that
  compiles its kernels → `{"warmup_s"}`;
- `render`: the named scene at `seed` (an opaque `UInt32`, so a new seed reuses the compiled
  kernel); `render_s` is the wall time of `mi.render` plus the evaluation of its result, and
  the image (height × width × bands, float32) goes to `out` when given;
- `reference`: the two halves of Mitsuba's own high-spp reference at the given seeds, cached
  in `out_dir` under a hash of the mesh, the environment and every setting → `{"paths"}`;
- `quit`.

The scene matches specgraph's standard scene as in `mitsuba_trace.py` (its docstring lists the
conventions): `perspective` with `fov_axis = "y"`, box filter, `max_depth` = ours + 1,
`rr_depth` 4, `roughplastic` for the glossy paint.
"""

import hashlib
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import peer_venv  # noqa: E402


class Worker:
    def __init__(self):
        import drjit as dr
        import mitsuba as mi
        import numpy as np

        self.dr, self.mi, self.np = dr, mi, np
        mi.set_variant("llvm_ad_spectral")
        self.cfg = None
        self.scenes = {}

    def scene_dict(self, w, h, sampler, spp):
        cfg, mi, np = self.cfg, self.mi, self.np
        cam = cfg["camera"]
        lams = np.arange(360.0, 831.0, 5.0)
        film = {"type": "specfilm", "width": w, "height": h, "component_format": "float32",
                "rfilter": {"type": "box"}}
        for i, (c, fwhm) in enumerate(cfg["bands"]):
            s = fwhm / 2.3548200450309493
            v = np.exp(-0.5 * ((lams - c) / s) ** 2)
            v /= v.sum() * 5.0  # unit area: a flat unit spectrum reads 1 in every band
            film[f"band{i:02d}"] = {"type": "spectrum",
                                    "value": [(float(a), float(b)) for a, b in zip(lams, v)]}
        return {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": cfg["max_depth"] + 1,
                           "rr_depth": cfg["rr_depth"]},
            "sensor": {
                "type": "perspective", "fov": cam["vfov_deg"], "fov_axis": "y",
                "to_world": mi.ScalarTransform4f().look_at(
                    origin=cam["look_from"], target=cam["look_at"], up=cam["up"]),
                "sampler": {"type": sampler, "sample_count": spp},
                "film": film,
            },
            "emitter": {"type": "envmap", "filename": cfg["env_rgb"]},
            "object": {"type": "obj", "filename": cfg["mesh"], "face_normals": False,
                       "bsdf": {"type": "roughplastic", "distribution": "ggx",
                                "alpha": cfg["roughness"], "int_ior": cfg["ior"],
                                "nonlinear": False,
                                "diffuse_reflectance": {"type": "rgb",
                                                        "value": cfg["paint_rgb"]}}},
        }

    def render(self, scene, spp, seed):
        """(image, wall seconds, CPU seconds of this process) of one render."""
        t, c = time.perf_counter(), time.process_time()
        img = self.mi.render(scene, spp=spp, seed=self.dr.opaque(self.mi.UInt32, seed))
        a = self.np.array(img, dtype=self.np.float32)  # forces the whole kernel to run
        return a, time.perf_counter() - t, time.process_time() - c

    def handle(self, req):
        cmd = req.get("cmd")
        if cmd == "setup":
            self.cfg = req["config"]
            self.dr.set_thread_count(int(self.cfg["threads"]))
            return {"mitsuba_version": self.mi.__version__, "threads": self.dr.thread_count()}
        if self.cfg is None:
            return {"error": "`setup` must come first"}
        if cmd == "load":
            spp = int(req["spp"])
            scene = self.mi.load_dict(self.scene_dict(int(req["width"]), int(req["height"]),
                                                      req["sampler"], spp))
            _, secs, _ = self.render(scene, spp, 0xFFFF)
            self.scenes[req["name"]] = (scene, spp)
            return {"warmup_s": secs}
        if cmd == "render":
            scene, spp = self.scenes[req["name"]]
            img, secs, cpu = self.render(scene, spp, int(req["seed"]))
            out = req.get("out")
            if out:
                tmp = out + ".tmp"
                img.tofile(tmp)
                os.replace(tmp, out)
            return {"render_s": secs, "cpu_s": cpu, "values": int(img.size)}
        if cmd == "reference":
            return self.reference(req)
        return {"error": f"unknown request `{cmd}`"}

    def reference(self, req):
        w, h, spp = int(req["width"]), int(req["height"]), int(req["spp"])
        key = hashlib.sha256()
        for f in (self.cfg["mesh"], self.cfg["env_rgb"]):
            with open(f, "rb") as fh:
                key.update(hashlib.sha256(fh.read()).digest())
        settings = {k: v for k, v in self.cfg.items() if k not in ("threads", "mesh", "env_rgb")}
        key.update(json.dumps([self.mi.__version__, settings, w, h, spp, req["sampler"]],
                              sort_keys=True).encode())
        key = key.hexdigest()[:16]
        want = w * h * len(self.cfg["bands"]) * 4
        paths, scene = [], None
        for seed in req["seeds"]:
            path = os.path.join(req["out_dir"], f"peer_ref_{key}_{w}x{h}_{spp}spp_s{seed}.f32")
            if not (os.path.exists(path) and os.path.getsize(path) == want):
                if scene is None:
                    scene = self.mi.load_dict(self.scene_dict(w, h, req["sampler"], spp))
                img, _, _ = self.render(scene, spp, int(seed))
                img.tofile(path + ".tmp")
                os.replace(path + ".tmp", path)
            paths.append(path)
        return {"paths": paths}


def main():
    peer_venv.ensure(__file__)
    worker = Worker()
    peer_venv.serve(worker.handle)


if __name__ == "__main__":
    main()
