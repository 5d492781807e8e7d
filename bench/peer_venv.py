"""The benchmark's Python peers (Mitsuba 3, Embree 4 through `embreex`) in bench/.venv.

Imported by the persistent workers of `specgraph-bench trace-peer` (`mitsuba_worker.py`,
`embree_worker.py`). `ensure(script)` installs the packages into bench/.venv on first use (pip
`mitsuba`, `numpy`, `embreex`; Debian's `libllvm19` for Mitsuba's LLVM variants when no
libLLVM is found) and re-executes `script` there; on failure it exits with status 3 and says
what is missing. Never a test or runtime dependency of specgraph.
"""

import os
import shutil
import subprocess
import sys

from mitsuba_trace import EXIT_UNAVAILABLE, VENV, VENV_PY, find_libllvm

PACKAGES = ["mitsuba", "numpy", "embreex"]
MODULES = "import mitsuba, numpy, embreex"


def fail(who, msg):
    print(f"{who}: {msg}", file=sys.stderr)
    sys.exit(EXIT_UNAVAILABLE)


def llvm_major(lib):
    """The major version in a libLLVM file name (`libLLVM-19.so`, `libLLVM.so.19.1`), 0 if none."""
    if not lib:
        return 0
    name = os.path.basename(lib)
    digits = "".join(c if c.isdigit() else " " for c in name).split()
    return int(digits[0]) if digits else 0


def ensure(script):
    """Re-run `script` (with its arguments) in bench/.venv once every package is there."""
    if os.environ.get("SPECGRAPH_PEER_READY") == "1":
        return
    who = os.path.basename(script)
    if not os.path.exists(VENV_PY):
        print(f"{who}: creating bench/.venv (once)", file=sys.stderr)
        if subprocess.run([sys.executable, "-m", "venv", VENV]).returncode != 0:
            fail(who, "cannot create the virtual environment bench/.venv (python3 -m venv failed)")
    if subprocess.run([VENV_PY, "-c", MODULES], capture_output=True).returncode != 0:
        print(f"{who}: installing {' '.join(PACKAGES)} into bench/.venv (once)", file=sys.stderr)
        # pip's own output goes to stderr: stdout is the worker's reply channel.
        r = subprocess.run([VENV_PY, "-m", "pip", "install", "-q"] + PACKAGES,
                           stdout=sys.stderr)
        if r.returncode != 0:
            fail(who, f"`pip install {' '.join(PACKAGES)}` failed: no wheel for this platform, "
                      "or no access to PyPI")
    lib = os.environ.get("DRJIT_LIBLLVM_PATH") or find_libllvm()
    # Dr.Jit 1.5's kernels use `fmaximum`, which LLVM 15's x86 backend cannot select (it
    # aborts: "LLVM ERROR: Cannot select … fmaximum"): an older libLLVM is as good as none.
    if not os.environ.get("DRJIT_LIBLLVM_PATH") and llvm_major(lib) < 19 and shutil.which("apt-get"):
        print(f"{who}: installing libllvm19 for Mitsuba's LLVM variants", file=sys.stderr)
        subprocess.run(["apt-get", "install", "-y", "-q", "libllvm19"], capture_output=True)
        lib = find_libllvm()
    env = dict(os.environ, SPECGRAPH_PEER_READY="1")
    if lib:
        env["DRJIT_LIBLLVM_PATH"] = lib
    os.execve(VENV_PY, [VENV_PY, os.path.abspath(script)] + sys.argv[1:], env)


def serve(handle):
    """The request loop: one JSON object per line on stdin, one reply per line on the original
    stdout. Anything the libraries print (C or Python) goes to stderr, so it can never be read
    as a reply."""
    import json

    replies = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        try:
            req = json.loads(line)
            if req.get("cmd") == "quit":
                replies.write(json.dumps({"ok": True}) + "\n")
                return
            reply = handle(req)
        except Exception as e:  # noqa: BLE001 - every failure is a reply naming it
            reply = {"error": f"{type(e).__name__}: {e}"}
        replies.write(json.dumps(reply) + "\n")
