#!/usr/bin/env python3
"""Embree 4 (PyPI `embreex`) as a persistent ray-query worker for `specgraph-bench trace-peer`:
the fraction-of-the-limit figure of issue 25 (benchmark only).

    python3 bench/embree_worker.py

`embreex` traces one ray at a time (`rtcIntersect1` / `rtcOccluded1`) holding the GIL, so the
benchmark starts one worker per thread, each with its own slice of the rays. Requests (one
JSON object per line on stdin; replies on stdout, see `peer_venv.serve`):

- `load`: the mesh from raw little-endian files (`vertices`: float32 × 3 per vertex, `indices`:
  uint32 × 3 per triangle) into a scene built with embreex's defaults → `{"build_s",
  "embree"}`;
- `rays`: rays `start .. start + count` of a raw float32 file (origin xyz, direction xyz per
  ray), kept under `name`;
- `trace`: the named rays, `query` `INTERSECT` (closest hit) or `OCCLUDED` (any hit), t from 0
  to 1e37 (embreex's default) → `{"secs", "hits"}`, `secs` the wall time of the query call;
- `quit`.
"""

import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import peer_venv  # noqa: E402


class Worker:
    def __init__(self):
        import numpy as np

        self.np = np
        self.scene = None
        self.rays = {}

    def handle(self, req):
        np = self.np
        cmd = req.get("cmd")
        if cmd == "load":
            from embreex import mesh_construction, rtcore_scene

            v = np.fromfile(req["vertices"], dtype="<f4").reshape(-1, 3)
            i = np.fromfile(req["indices"], dtype="<u4").reshape(-1, 3).astype(np.int32)
            t = time.perf_counter()
            self.scene = rtcore_scene.EmbreeScene()
            self.mesh = mesh_construction.TriangleMesh(self.scene, v, i)
            # embreex commits (builds the BVH) on the first query: do it here, off the clock.
            one = np.zeros((1, 3), dtype=np.float32)
            self.scene.run(one, one + np.float32(1.0))
            from importlib.metadata import version

            return {"build_s": time.perf_counter() - t, "embree": version("embreex"),
                    "triangles": int(i.shape[0])}
        if cmd == "rays":
            start, count = int(req["start"]), int(req["count"])
            r = np.fromfile(req["path"], dtype="<f4", offset=24 * start, count=6 * count)
            r = r.reshape(-1, 6)
            self.rays[req["name"]] = (np.ascontiguousarray(r[:, :3]),
                                      np.ascontiguousarray(r[:, 3:]))
            return {"rays": int(r.shape[0])}
        if cmd == "trace":
            if self.scene is None:
                return {"error": "`load` must come first"}
            o, d = self.rays[req["name"]]
            query = req["query"]
            t = time.perf_counter()
            ids = self.scene.run(o, d, query=query)
            secs = time.perf_counter() - t
            # INTERSECT gives the primitive id or -1; OCCLUDED 0 when occluded, else -1.
            return {"secs": secs, "hits": int((ids >= 0).sum())}
        return {"error": f"unknown request `{cmd}`"}


def main():
    peer_venv.ensure(__file__)
    worker = Worker()
    peer_venv.serve(worker.handle)


if __name__ == "__main__":
    main()
