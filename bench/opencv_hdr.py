#!/usr/bin/env python3
"""OpenCV's Debevec calibration + merge on specgraph's synthetic brackets (benchmark only).

Usage: python3 bench/opencv_hdr.py FOLDER
       python3 bench/opencv_hdr.py --loo OUT K1,K2,.. FILE:TIME_S...

FOLDER is what `synthetic_capture` wrote (e.g. the brackets of
`cargo run --release -p specgraph-bench -- capture`, which runs this script on them): exposure_*.png,
exposures.csv (file,time_s) and camera_rgb.pfm (the true linear camera RGB). The script creates
bench/.venv with opencv-python-headless and numpy on first use (never a runtime dependency of
specgraph), runs cv2.createCalibrateDebevec + cv2.createMergeDebevec, and prints one JSON line:
median and p95 relative error after one global scale (the median ratio, as specgraph's
`relative_errors`, specgraph-capture's metrics.rs), and the times in ms (reading the PNGs, calibrating, merging).

`--loo` is the leave-one-out protocol on real photographs (issue 14), done as an OpenCV user
would: cv2.imread each file (which applies the EXIF orientation), AlignMTB on the whole series,
then for each held-out index K (in the order given, sorted by time by the caller): CalibrateDebevec
+ MergeDebevec on the other aligned exposures. It writes OUT/cv_K.pfm (the merge, RGB),
OUT/cv_K_response.csv (code,R,G,B) and OUT/cv_K_held.png (the aligned held-out exposure) for the
benchmark to score with the same code as specgraph's merge, and prints one JSON line of times
and AlignMTB's shifts.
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


def write_pfm(path, rgb, np):
    h, w, _ = rgb.shape
    with open(path, "wb") as f:
        f.write(b"PF\n%d %d\n-1.0\n" % (w, h))
        f.write(np.ascontiguousarray(rgb[::-1], dtype="<f4").tobytes())  # rows bottom to top


def loo(out, held, pairs):
    import cv2
    import numpy as np

    cv2.setNumThreads(2)
    cv2.setRNGSeed(0)  # CalibrateDebevec picks random sample pixels
    names = [p.rsplit(":", 1)[0] for p in pairs]
    times = np.array([float(p.rsplit(":", 1)[1]) for p in pairs], dtype=np.float32)
    t0 = time.perf_counter()
    images = []
    for name in names:
        img = cv2.imread(name, cv2.IMREAD_COLOR)
        if img is None:
            raise SystemExit(f"{name}: cannot read")
        images.append(img)
    align = cv2.createAlignMTB()
    pivot = images[len(images) // 2]
    gp = cv2.cvtColor(pivot, cv2.COLOR_BGR2GRAY)
    shifts = [[int(v) for v in align.calculateShift(gp, cv2.cvtColor(i, cv2.COLOR_BGR2GRAY))] for i in images]
    # What AlignMTB.process does (shift of each image against the middle one, then shiftMat),
    # spelled out because the Python binding cannot fill a list passed as its output.
    aligned = [align.shiftMat(i, np.array(s)) for i, s in zip(images, shifts)]
    t1 = time.perf_counter()
    for k in held:
        idx = [j for j in range(len(images)) if j != k]
        imgs = [aligned[j] for j in idx]
        ts = times[idx]
        response = cv2.createCalibrateDebevec().process(imgs, ts)
        hdr = cv2.createMergeDebevec().process(imgs, ts, response)
        write_pfm(os.path.join(out, f"cv_{k}.pfm"), hdr[..., ::-1], np)
        with open(os.path.join(out, f"cv_{k}_response.csv"), "w") as f:
            f.write("code,R,G,B\n")
            for z in range(256):
                b, g, r = (float(v) for v in response[z, 0])
                f.write(f"{z},{r!r},{g!r},{b!r}\n")
        cv2.imwrite(os.path.join(out, f"cv_{k}_held.png"), aligned[k])
    t2 = time.perf_counter()
    print(json.dumps({
        "tool": f"OpenCV {cv2.__version__} AlignMTB + CalibrateDebevec + MergeDebevec",
        "shifts": shifts,
        "align_ms": 1e3 * (t1 - t0),
        "merge_ms": 1e3 * (t2 - t1),
    }))


def main():
    ensure_venv()
    import cv2
    import numpy as np

    if len(sys.argv) >= 5 and sys.argv[1] == "--loo":
        return loo(sys.argv[2], [int(k) for k in sys.argv[3].split(",")], sys.argv[4:])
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
