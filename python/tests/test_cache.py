"""Python's cache is the CLI's (issue 22, must-show "a run with a cache cap and an `s3://` cache
behaves as the CLI's"): both open it through one library (`cli/app`, `specgraph_app::cache`), and
these tests check it from outside, against the `specgraph` binary on the same graph:

- by default a run writes the CLI's folder beside the graph, and the CLI is served from it;
- with a cap (`cache_size=`, or SPECGRAPH_CACHE_SIZE) the disk cache is within the cap after a
  run, as the CLI's is with `--cache-size`, measured by `specgraph cache stats` and by summing
  the files; a cap that is not a size is the CLI's error;
- an `s3://` cache on a real S3 server (SeaweedFS under CI, from `.ci/setup-cluster.sh`): a run
  writes entries to the bucket, a second run in a fresh process with an empty local cache is
  served from the bucket (every node `cached`), with the statuses the CLI gives.

The S3 test skips loudly without the server's SPECGRAPH_TEST_S3_* variables, and fails under
CI=true."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import pytest

import specgraph
from conftest import cli, project, run_cli

GRAPH = "colorimetry.ron"
# colorimetry.ron without its two sinks (write_table, chromaticity_plot).
NOT_SINKS = ["spectra", "illuminant", "xyz"]


def cache_stats(cwd: Path, cache: str, cap: str, env: Optional[Dict[str, str]] = None) -> Tuple[int, int, int]:
    """(entries, bytes, cap in bytes) as `specgraph cache stats` reports them."""
    args = ["cache", "stats", "--cache", cache, "--cache-size", cap]
    r = subprocess.run([str(cli()), *args], cwd=cwd, capture_output=True, text=True, env=env)
    assert r.returncode == 0, f"{args}\n{r.stdout}\n{r.stderr}"
    # "<dir>: N entries, M blobs of …, 51.1 KiB of a 30.0 KiB cap (B of C bytes), …"
    m = re.search(r": (\d+) entries, .*\((\d+) of (\d+) bytes\)", r.stdout)
    assert m, r.stdout
    return int(m.group(1)), int(m.group(2)), int(m.group(3))


def files_bytes(cache: Path) -> int:
    """What the entries and blobs take, counted here rather than by specgraph."""
    return sum(p.stat().st_size for p in cache.rglob("*") if p.suffix in (".entry", ".blob"))


def statuses(stats: List[Dict[str, object]]) -> Dict[str, str]:
    return {str(s["id"]): str(s["status"]) for s in stats}


def cli_statuses(cwd: Path, args: List[str], env: Optional[Dict[str, str]] = None) -> Tuple[Dict[str, str], str]:
    stats = cwd / "stats.json"
    r = subprocess.run(
        [str(cli()), *args, "--stats-json", str(stats)], cwd=cwd, capture_output=True, text=True, env=env
    )
    assert r.returncode == 0, f"specgraph {' '.join(args)}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"
    return statuses(json.loads(stats.read_text())["nodes"]), r.stdout


def test_by_default_a_run_writes_the_clis_cache_beside_the_graph(tmp_path):
    graph = project(tmp_path, GRAPH)
    r = specgraph.load(graph).run(targets=NOT_SINKS)
    assert set(statuses(r.stats).values()) == {"computed"}, r.stats
    assert (graph.parent / ".specgraph-cache").is_dir()
    # The CLI with no cache option opens the same folder: Python's entries serve it.
    got, _ = cli_statuses(tmp_path, ["run", str(graph), *sum((["--target", t] for t in NOT_SINKS), [])])
    assert got == {n: "cached" for n in NOT_SINKS}, got


def full_size(tmp_path: Path) -> Tuple[int, int]:
    """(entries, bytes) of the whole graph's cache with the default cap, written by the CLI."""
    root = tmp_path / "full"
    graph = project(root, GRAPH)
    run_cli(root, ["run", str(graph)])
    n, b, cap = cache_stats(root, str(graph.parent / ".specgraph-cache"), "10G")
    assert n == 5 and cap == 10 << 30
    return n, b


def test_a_cache_size_cap_keeps_the_disk_cache_within_it_as_the_clis(tmp_path):
    n_full, full = full_size(tmp_path)
    # 60 % of what a run writes, as text with a unit: the cap cannot keep everything.
    kib = full * 6 // 10 // 1024
    assert kib >= 4, f"colorimetry.ron's cache is {full} bytes: too small for this test"
    cap_text, cap = f"{kib}K", kib * 1024

    py = tmp_path / "py"
    g = specgraph.load(project(py, GRAPH))
    r = g.run(cache_size=cap_text)
    assert set(statuses(r.stats).values()) == {"computed"}, r.stats
    py_cache = py / "graphs" / ".specgraph-cache"

    cl = tmp_path / "cli"
    graph = project(cl, GRAPH)
    cli_st, _ = cli_statuses(cl, ["run", str(graph), "--cache-size", cap_text])
    assert cli_st == statuses(r.stats)
    cli_cache = cl / "graphs" / ".specgraph-cache"

    for who, root, cache in (("python", py, py_cache), ("cli", cl, cli_cache)):
        n, b, c = cache_stats(root, str(cache), cap_text)
        assert c == cap, (who, c)
        assert b <= cap, f"{who}: {b} bytes in the cache over the {cap}-byte cap"
        assert files_bytes(cache) <= cap, (who, files_bytes(cache), cap)
        assert 1 <= n < n_full, f"{who}: {n} entries; the cap must evict some, not all"

    # The same cap from SPECGRAPH_CACHE_SIZE, the CLI's fallback, in a fresh interpreter.
    env_root = tmp_path / "env"
    graph = project(env_root, GRAPH)
    child = "import sys, specgraph; specgraph.load(sys.argv[1]).run()"
    env = {**os.environ, "SPECGRAPH_CACHE_SIZE": cap_text}
    p = subprocess.run([sys.executable, "-c", child, str(graph)], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    n, b, _ = cache_stats(env_root, str(graph.parent / ".specgraph-cache"), cap_text)
    assert b <= cap and 1 <= n < n_full, (n, b, cap)


def test_a_cap_that_is_not_a_size_is_the_clis_error(tmp_path):
    graph = project(tmp_path, GRAPH)
    with pytest.raises(ValueError) as e:
        specgraph.load(graph).run(cache_size="lots")
    r = subprocess.run([str(cli()), "run", str(graph), "--cache-size", "lots"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip() == f"error: {e.value}", (r.stderr, str(e.value))
    assert str(e.value).startswith("cache size `lots`: ")
    # Bytes as an int are a size too; no_cache ignores the cap, as --no-cache does.
    assert specgraph.load(graph).run(cache_size=1 << 20, targets=["xyz"]).status("xyz") == "computed"
    specgraph.load(graph).run(cache_size="lots", no_cache=True, targets=["xyz"])
    with pytest.raises(ValueError, match="conflict"):
        specgraph.load(graph).run(cache=tmp_path / "c", no_cache=True)


S3_VARS = [
    "SPECGRAPH_TEST_S3_ENDPOINT",
    "SPECGRAPH_TEST_S3_REGION",
    "SPECGRAPH_TEST_S3_BUCKET",
    "SPECGRAPH_TEST_S3_KEY_ID",
    "SPECGRAPH_TEST_S3_SECRET",
]


def s3_env() -> Tuple[Dict[str, str], str]:
    """The environment that points the engine at the test bucket (the AWS_* variables the
    engine's S3 client reads, core/src/cache/object.rs), and a fresh s3:// URL."""
    missing = [v for v in S3_VARS if not os.environ.get(v)]
    if missing:
        msg = (
            f"An S3 server (SeaweedFS in CI) is not running: {', '.join(missing)} not set. Start it "
            "with `source .ci/lib.sh; source .ci/setup-cluster.sh` (as root)."
        )
        if os.environ.get("CI") == "true":
            pytest.fail("CI=true: " + msg)
        print(f"\n!!!!!!!! SKIPPED: {msg} !!!!!!!!\n", file=sys.stderr)
        pytest.skip("LOUD SKIP: " + msg)
    # Only the test server's settings: a developer's own AWS settings must not leak in.
    env = {k: v for k, v in os.environ.items() if not k.startswith("AWS_")}
    env.update(
        AWS_ENDPOINT_URL=os.environ["SPECGRAPH_TEST_S3_ENDPOINT"],
        AWS_REGION=os.environ["SPECGRAPH_TEST_S3_REGION"],
        AWS_ACCESS_KEY_ID=os.environ["SPECGRAPH_TEST_S3_KEY_ID"],
        AWS_SECRET_ACCESS_KEY=os.environ["SPECGRAPH_TEST_S3_SECRET"],
    )
    url = f"s3://{os.environ['SPECGRAPH_TEST_S3_BUCKET']}/py-test-{os.getpid()}-{time.time_ns()}"
    return env, url


# One run in a fresh interpreter (a "machine"): the graph, the cache URL, the local cache, the
# targets; prints the run's stats records.
CHILD = textwrap.dedent(
    """
    import json, sys
    import specgraph
    graph, url, local, targets = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
    r = specgraph.load(graph).run(cache=url, local_cache=local, targets=targets or None)
    print(json.dumps(r.stats))
    """
)


def py_machine(root: Path, env: Dict[str, str], url: str, targets: List[str]) -> Dict[str, str]:
    graph = project(root, GRAPH)
    local = root / "local-cache"
    assert not local.exists()
    p = subprocess.run(
        [sys.executable, "-c", CHILD, str(graph), url, str(local), json.dumps(targets)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert p.returncode == 0, p.stderr
    assert local.is_dir(), "an s3:// cache is read through the local one"
    return statuses(json.loads(p.stdout.strip().splitlines()[-1]))


def test_an_s3_cache_serves_a_second_machine_as_the_clis_does(tmp_path):
    env, url = s3_env()
    first = py_machine(tmp_path / "a", env, url, [])
    assert set(first.values()) == {"computed"}, first
    # The bucket holds the run's entries: all five nodes (sinks are cached too).
    r = subprocess.run(
        [str(cli()), "cache", "stats", "--cache", url], cwd=tmp_path, capture_output=True, text=True, env=env
    )
    assert r.returncode == 0, r.stderr
    m = re.search(r"^" + re.escape(url) + r"[^:]*: (\d+) entries", r.stdout)
    assert m and int(m.group(1)) >= 5, r.stdout
    # Machine 2: a fresh interpreter, an empty local cache, the same bucket.
    second = py_machine(tmp_path / "b", env, url, NOT_SINKS)
    assert second == {n: "cached" for n in NOT_SINKS}, second
    # Machine 3: the CLI, the same options, gives the same statuses, every hit from the bucket.
    c = tmp_path / "c"
    graph = project(c, GRAPH)
    targets = sum((["--target", t] for t in NOT_SINKS), [])
    got, out = cli_statuses(
        c, ["run", str(graph), "--cache", url, "--local-cache", str(c / "local-cache"), *targets], env
    )
    assert got == second, (got, second)
    assert f"({len(NOT_SINKS)} from {url})" in out, out
    run_cli_env(c, ["cache", "clear", "--cache", url], env)


def run_cli_env(cwd: Path, args: List[str], env: Dict[str, str]) -> None:
    r = subprocess.run([str(cli()), *args], cwd=cwd, capture_output=True, text=True, env=env)
    assert r.returncode == 0, f"{args}\n{r.stdout}\n{r.stderr}"
