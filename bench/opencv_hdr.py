#!/usr/bin/env python3
"""OpenCV's Debevec calibration + merge on specgraph's synthetic brackets (benchmark only).

Usage: python3 bench/opencv_hdr.py FOLDER

FOLDER is what `synthetic_capture` wrote (e.g. by
`cargo run --release -p specgraph-nodes --example capture_bench FOLDER`): exposure_*.png,
exposures.csv (file,time_s) and camera_rgb.pfm (the true linear camera RGB). The script creates
bench/.venv with opencv-python-headless and numpy on first use (never a runtime dependency of
specgraph), runs cv2.createCalibrateDebevec + cv2.createMergeDebevec, and prints one JSON line:
median and p95 relative error after one global scale (the median ratio, as specgraph's
`relative_errors`), and the times in ms (reading the PNGs, calibrating, merging).
"""
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")
VPY = os.path.join(VENV, "bin", "python")


def ensure_venv():
    if os.path.abspath(sys.prefix) == os.path.abspath(VENV):
        return
    if not os.path.exists(VPY):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([VPY, "-m", "pip", "install", "--quiet", "opencv-python-headless", "numpy"])
    os.execv(VPY, [VPY] + sys.argv)


def read_pfm(path, np):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        if kind != b"PF":
            raise SystemExit(f"{path}: not a colour PFM")
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    if data.size != w * h * 3:
        raise SystemExit(f"{path}: {data.size} floats for {w}x{h}x3")
    return data.reshape(h, w, 3)[::-1]  # PFM rows run bottom to top


def main():
    ensure_venv()
    import cv2
    import numpy as np

    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    folder = sys.argv[1]
    rows = [l.strip().split(",") for l in open(os.path.join(folder, "exposures.csv")) if l.strip()][1:]
    cv2.setNumThreads(2)
    t0 = time.perf_counter()
    images = []
    for name, _ in rows:
        img = cv2.imread(os.path.join(folder, name), cv2.IMREAD_COLOR)
        if img is None:
            raise SystemExit(f"{name}: cannot read")
        images.append(img)
    times = np.array([float(t) for _, t in rows], dtype=np.float32)
    t1 = time.perf_counter()
    response = cv2.createCalibrateDebevec().process(images, times)
    t2 = time.perf_counter()
    hdr = cv2.createMergeDebevec().process(images, times, response)
    t3 = time.perf_counter()
    est = hdr[..., ::-1].astype(np.float64)  # BGR -> RGB
    truth = read_pfm(os.path.join(folder, "camera_rgb.pfm"), np).astype(np.float64)
    ok = (truth > 0) & (est > 0)
    scale = np.median(truth[ok] / est[ok])
    pos = truth > 0
    err = np.abs(est[pos] * scale - truth[pos]) / truth[pos]
    print(json.dumps({
        "tool": f"OpenCV {cv2.__version__} CalibrateDebevec + MergeDebevec",
        "median": float(np.median(err)),
        "p95": float(np.percentile(err, 95)),
        "read_ms": 1e3 * (t1 - t0),
        "calibrate_ms": 1e3 * (t2 - t1),
        "merge_ms": 1e3 * (t3 - t2),
        "total_ms": 1e3 * (t3 - t0),
    }))


if __name__ == "__main__":
    main()
