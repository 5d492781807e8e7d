#!/usr/bin/env python3
"""OpenImageIO writing the same OpenEXR as specgraph (benchmark only).

Usage: python3 bench/oiio_exr.py RAW WIDTH HEIGHT NAMES COMPRESSION OUT REPS

RAW holds WIDTH x HEIGHT pixels of len(NAMES) interleaved little-endian f32 channels (what
specgraph's writer received); NAMES is a text file with one channel name per line; COMPRESSION
an OpenImageIO compression name ("zip" = zlib over 16 scan lines, specgraph's `Zip`; "piz";
"none"). The image is written as FLOAT scan lines to OUT, REPS times; the script prints one JSON
line with the median write time in ms (ImageOutput open + write_image + close: encoding,
compression and the file write) and the file size. It installs OpenImageIO and numpy into
bench/.venv on first use: never a runtime or test dependency of specgraph.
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
    """Re-run under bench/.venv with OpenImageIO importable (the venv is shared with the other
    benchmark scripts, so check for the package, not for the venv)."""
    if os.path.abspath(sys.prefix) != os.path.abspath(VENV):
        if not os.path.exists(VPY):
            subprocess.check_call([sys.executable, "-m", "venv", VENV])
        os.execv(VPY, [VPY] + sys.argv)
    try:
        import OpenImageIO  # noqa: F401
        import numpy  # noqa: F401
    except ImportError:
        subprocess.check_call([VPY, "-m", "pip", "install", "--quiet", "OpenImageIO", "numpy"])
        os.execv(VPY, [VPY] + sys.argv)


def main():
    if len(sys.argv) != 8:
        raise SystemExit(__doc__)
    ensure_venv()
    import numpy as np
    import OpenImageIO as oiio

    raw, w, h, names_file, compression, out, reps = sys.argv[1:]
    w, h, reps = int(w), int(h), int(reps)
    names = [l.strip() for l in open(names_file) if l.strip()]
    c = len(names)
    data = np.fromfile(raw, dtype="<f4")
    if data.size != w * h * c:
        raise SystemExit(f"{raw}: {data.size} floats for {w}x{h}x{c}")
    data = data.reshape(h, w, c)
    spec = oiio.ImageSpec(w, h, c, oiio.FLOAT)
    spec.channelnames = tuple(names)
    spec.attribute("compression", compression)
    times = []
    for _ in range(reps + 1):  # the first is a warm-up
        t0 = time.perf_counter()
        o = oiio.ImageOutput.create(out)
        if o is None or not o.open(out, spec):
            raise SystemExit(f"cannot open {out}: {oiio.geterror()}")
        if not o.write_image(data):
            raise SystemExit(f"write failed: {o.geterror()}")
        o.close()
        times.append((time.perf_counter() - t0) * 1e3)
    times = sorted(times[1:])
    print(json.dumps({
        "tool": f"OpenImageIO {oiio.__version__}",
        "threads": oiio.get_int_attribute("threads"),
        "ms": times[len(times) // 2],
        "bytes": os.path.getsize(out),
    }))


if __name__ == "__main__":
    main()
