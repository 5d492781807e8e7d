"""Shared fixtures: the repository, the `specgraph` CLI binary, and copies of shipped graphs in
temporary folders (a graph's outputs land in `../out` beside its folder, so every test writes
into its own tmp_path)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Dict, List, Sequence

import pytest

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def cli() -> Path:
    p = Path(os.environ.get("SPECGRAPH_CLI", REPO / "target" / "release" / "specgraph"))
    if not p.exists():
        msg = f"the specgraph CLI binary is missing ({p}): cargo build --release -p specgraph-cli"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip("LOUD SKIP: " + msg)
    return p


def run_cli(cwd: Path, args: Sequence[str]) -> subprocess.CompletedProcess:
    r = subprocess.run([str(cli()), *args], cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, f"specgraph {' '.join(args)}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"
    return r


def project(root: Path, graph: str) -> Path:
    """A folder holding graphs/<graph> copied from the repository; returns the graph's path."""
    (root / "graphs").mkdir(parents=True, exist_ok=True)
    dst = root / "graphs" / Path(graph).name
    src = REPO / "graphs" / graph if (REPO / "graphs" / graph).exists() else HERE / "graphs" / graph
    shutil.copy(src, dst)
    return dst


def set_args(overrides: Dict[str, object]) -> List[str]:
    out: List[str] = []
    for k, v in overrides.items():
        out += ["--set", f"{k}={v}"]
    return out
