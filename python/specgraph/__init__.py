"""specgraph from Python: run multispectral image-based-lighting graphs, get numpy arrays.

    import specgraph
    g = specgraph.load("graphs/paper.ron")
    r = g.run()
    r["trace"]          # the 6-band render, H×W×6 float32, a view of the engine's buffer

- ``load(path)`` → :class:`Graph`; ``Graph.set("id.param", value)`` is ``--set``;
  ``Graph.set("id", array)`` feeds a value in place of node ``id``.
- ``Graph.run(cache=, threads=, targets=, progress=, local_cache=, cache_size=, no_cache=)`` →
  :class:`Result`, indexed the way graph inputs are written (``r["trace"]``,
  ``r["trace.mask"]``); ``r.stats`` are the CLI's ``--stats-json`` records. The cache options
  and their defaults are ``specgraph run``'s (a folder or ``s3://``, a cap).
- ``relight``, ``read_exr`` / ``write_exr``, ``nodes()``.
- ``@node(...)``: a node type written in Python, scheduled and cached like a built-in.
- Errors: :class:`GraphError` (``.problems`` with line and column), :class:`NodeError`.
"""

from __future__ import annotations

import inspect
import os
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Union

from . import _specgraph
from ._types import Image, Matrix, Samples, Sensitivity, Spectrum

__version__: str = _specgraph.__version__

__all__ = [
    "load",
    "Graph",
    "Result",
    "relight",
    "read_exr",
    "write_exr",
    "nodes",
    "node",
    "GraphError",
    "NodeError",
    "Problem",
    "Image",
    "Samples",
    "Spectrum",
    "Sensitivity",
    "Matrix",
]

PathLike = Union[str, "os.PathLike[str]"]


class Problem:
    """One problem in a graph file, as the CLI prints it (``path:line:col: error[code]: …``)."""

    __slots__ = ("code", "message", "node", "path", "line", "column", "help")

    def __init__(self, d: Mapping[str, Any]) -> None:
        self.code: str = d["code"]
        self.message: str = d["message"]
        self.node: Optional[str] = d["node"]
        self.path: str = d["path"]
        #: 1-based line and column in the graph file (0 when the problem has no place).
        self.line: int = d["line"]
        self.column: int = d["column"]
        self.help: Optional[str] = d["help"]

    def __repr__(self) -> str:
        return f"<Problem {self.code} at {self.line}:{self.column}: {self.message}>"

    def __str__(self) -> str:
        node = f"node `{self.node}`: " if self.node else ""
        where = f"{self.path}:{self.line}:{self.column}" if self.line else self.path
        return f"{where}: error[{self.code}]: {node}{self.message}"


class GraphError(ValueError):
    """The graph file (or a ``set``) has problems; nothing was run. ``.problems`` lists every
    one, with its line and column, as ``specgraph validate`` does."""

    def __init__(self, message: str, problems: Sequence[Mapping[str, Any]] = ()) -> None:
        super().__init__(message)
        self.problems: List[Problem] = [Problem(p) for p in problems]


class NodeError(RuntimeError):
    """One or more nodes failed during a run. Independent branches still finished:
    ``.result`` holds their values. ``.node`` is the first failed node's id, ``.failures``
    maps every failed or skipped node id to its message (a Python node's message holds its
    traceback)."""

    def __init__(self, message: str, node: str, failures: Dict[str, str], result: "Result") -> None:
        super().__init__(message)
        self.node = node
        self.failures = failures
        self.result = result


class Result:
    """The values and statistics of one run. ``r["id"]`` is node ``id``'s first output,
    ``r["id.port"]`` its port ``port``: images as :class:`Image` (H×W×C float32), sample sets as
    :class:`Samples`, spectra as :class:`Spectrum`, tables as dicts of columns, files as lists
    of records. Arrays are read-only views of the engine's buffers, kept alive by the arrays
    themselves; a display image (``display`` node) comes as its display codes (uint8 for the
    default 8-bit encoding: the PNG's pixels)."""

    def __init__(self, raw: Any) -> None:
        self._raw = raw
        self._values: Dict[str, Any] = {}

    def __getitem__(self, key: str) -> Any:
        v = self._values.get(key)
        if v is None:
            try:
                v = self._raw.get(key)
            except KeyError as e:
                raise KeyError(e.args[0]) from None
            self._values[key] = v
        return v

    def __contains__(self, key: str) -> bool:
        try:
            self[key]
            return True
        except KeyError:
            return False

    def keys(self) -> List[str]:
        """Ids of the nodes that produced values in this run."""
        return list(self._raw.keys())

    def __iter__(self) -> Iterator[str]:
        return iter(self.keys())

    @property
    def stats(self) -> List[Dict[str, Any]]:
        """One record per node the run needed: ``id``, ``type``, ``status`` (computed, cached,
        failed, skipped), ``ms``, ``bytes`` — the CLI's ``--stats-json`` records."""
        return list(self._raw.stats())

    @property
    def stats_json(self) -> str:
        """Exactly the text ``specgraph run --stats-json`` writes."""
        return str(self._raw.stats_json())

    @property
    def total_ms(self) -> float:
        return float(self._raw.total_ms)

    @property
    def warnings(self) -> List[str]:
        """Warnings and notes the nodes raised, as ``node `id`: text``."""
        return [f"{kind}: node `{n}`: {t}" for n, kind, t in self._raw.messages()]

    def status(self, node_id: str) -> Optional[str]:
        """``computed``, ``cached``, ``failed`` or ``skipped``; None if the run did not need it."""
        for s in self.stats:
            if s["id"] == node_id:
                return str(s["status"])
        return None

    def buffer_address(self, key: str) -> Optional[int]:
        """Address of the engine's buffer behind ``key`` (to check that an array is a view)."""
        return self._raw.buffer_address(key)

    def __repr__(self) -> str:
        counts: Dict[str, int] = {}
        for s in self.stats:
            counts[s["status"]] = counts.get(s["status"], 0) + 1
        parts = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
        return f"<specgraph.Result {parts} in {self.total_ms:.1f} ms>"


ProgressCallback = Callable[[Dict[str, Any], int, int], Any]


class Graph:
    """A loaded, validated graph file. Changes (``set``) are validated at once; a run reuses
    this graph's in-memory cache, so a second run recomputes only what a change reaches."""

    def __init__(self, path: PathLike, plugins: Sequence[PathLike] = ()) -> None:
        self._g = _specgraph.Graph(os.fspath(path), [os.fspath(p) for p in plugins])

    @property
    def path(self) -> Path:
        return Path(self._g.path)

    @property
    def nodes(self) -> List[str]:
        """Node ids, in file order."""
        return list(self._g.node_ids)

    def types(self) -> Dict[str, str]:
        """Node id → node type (``value`` for a fed node)."""
        return dict(self._g.node_types)

    def set(self, key: str, value: Any) -> "Graph":
        """``set("id.param[.field]", value)``: override a param, like ``--set``. A ``str`` is
        RON text exactly as after ``--set id.param=`` (a bare word such as ``A`` is a string);
        numbers, bools, lists and dicts are written as RON for you.

        ``set("id", value)``: feed a value in place of node ``id`` (an :class:`Image`,
        :class:`Samples`, :class:`Spectrum`, a plain H×W×C array for an image port, a dict of
        columns for a table). The value is copied once into an engine buffer (the engine owns
        and caches its buffers; a numpy array can change under it).

        Raises :class:`GraphError` (with the located problems) and leaves the graph as it was
        if the change does not validate. Returns the graph, so calls chain."""
        self._g.set(key, value)
        return self

    def reset(self) -> "Graph":
        """Forget every ``set``."""
        self._g.reset()
        return self

    def run(
        self,
        cache: Union[None, bool, PathLike] = None,
        threads: Optional[int] = None,
        targets: Optional[Sequence[str]] = None,
        progress: Optional[ProgressCallback] = None,
        checked: bool = False,
        *,
        local_cache: Optional[PathLike] = None,
        cache_size: Union[None, str, int] = None,
        no_cache: bool = False,
    ) -> Result:
        """Run the graph (its sinks, or ``targets`` and what they need).

        The cache options are ``specgraph run``'s, with its defaults (one library decides for
        both): by default the disk cache ``.specgraph-cache/`` beside the graph, shared with
        the CLI. ``cache``: a folder (``--cache DIR``) or ``"s3://bucket/prefix"``, an
        S3-compatible object store (endpoint and credentials from the standard ``AWS_*``
        variables and files), read through the local disk cache ``local_cache`` (default:
        beside the graph). ``cache_size``: the disk cache's cap, least recently used entries
        evicted first, as text (``"200M"``, ``"10GiB"``) or bytes; default
        ``SPECGRAPH_CACHE_SIZE`` or 10 GiB. ``no_cache=True``: no disk or object store
        (``--no-cache``). Runs with the same cache options reuse this graph's in-memory
        cache, so a second run recomputes only what a change reaches; ``cache=False`` drops
        that too (no cache at all), ``cache=True`` is the default folder.

        ``threads``: worker threads (default one per core). ``progress(record, done, total)``
        is called after each node with its stats record. ``checked``: Gaffer-style checked
        cache (recompute hits and compare).

        The interpreter lock is released while the engine runs; Python nodes take it only
        while they run. Raises :class:`NodeError` if any node failed (after the independent
        branches finished); ``ValueError`` for a cap that is not a size, ``RuntimeError`` for
        a cache that cannot be opened (an unreachable S3 endpoint, a missing bucket), each
        with the CLI's message."""
        if cache is not None and not isinstance(cache, bool):
            cache = os.fspath(cache)
        raw = self._g.run(
            cache,
            threads,
            list(targets or []),
            progress,
            checked,
            None if local_cache is None else os.fspath(local_cache),
            cache_size,
            no_cache,
        )
        result = Result(raw)
        failures = raw.failures()
        if failures:
            lines = [f"node `{i}` ({t}) {s}: {m}" for i, t, s, m in failures]
            first = next((f for f in failures if f[2] == "failed"), failures[0])
            raise NodeError("\n".join(lines), first[0], {f[0]: f[3] for f in failures}, result)
        return result

    def __repr__(self) -> str:
        return repr(self._g)


def load(path: PathLike, plugins: Sequence[PathLike] = ()) -> Graph:
    """Load and validate a graph file (``specgraph validate``): raises :class:`GraphError`
    listing every problem with its line and column. ``plugins``: node plugin libraries."""
    return Graph(path, plugins)


def nodes(plugins: Sequence[PathLike] = ()) -> List[Dict[str, Any]]:
    """The node catalogue (``specgraph nodes``): for each type its ``type``, ``version``,
    ``doc``, ``inputs``/``outputs`` (name, type, required, doc), default ``params`` (RON),
    ``sink`` and ``origin`` (builtin, python, or the plugin's name)."""
    return list(_specgraph.nodes([os.fspath(p) for p in plugins]))


def relight(
    source: Union[PathLike, Image],
    illuminant: str = "D65",
    *,
    display: str = "srgb",
    transfer: str = "",
    observer: str = "CIE1931_2",
    gamut: str = "Clip",
    adaptation: str = "None",
    y_white: float = 100.0,
    dtype: str = "uint8",
    reconstruction: Optional[Matrix] = None,
) -> Image:
    """Step B with no graph: relight an N-band EXR written by ``write_image`` (or a spectral
    EXR, or an :class:`Image` — an N-band one needs ``reconstruction``, its Wiener matrix,
    unless it carries it) under ``illuminant`` and encode it for ``display``; the same code as
    ``specgraph relight``, so ``dtype="uint8"`` gives exactly the PNG's pixels. ``dtype``:
    uint8, uint16 (the 16-bit PNG's) or float32 (encoded, unquantised). Returns H×W×3."""
    if isinstance(source, (str, os.PathLike)):
        source = os.fspath(source)
    arr, warnings, out_of_gamut = _specgraph._relight(
        source,
        illuminant,
        display,
        transfer,
        observer,
        gamut,
        adaptation,
        float(y_white),
        dtype,
        reconstruction,
        os.getcwd(),
    )
    img = Image(arr, space=display, encoded=True)
    img._sg_meta["warnings"] = list(warnings)
    img._sg_meta["out_of_gamut"] = int(out_of_gamut)
    return img


def read_exr(path: PathLike) -> Image:
    """Read an OpenEXR file: a specgraph N-band file (band names, ``.wavelengths`` = band
    centres, the reconstruction matrix in ``.attrs``), a Fichet et al. 2021 spectral file
    (``.wavelengths``), or any float EXR."""
    return _specgraph.read_exr(os.fspath(path))


def write_exr(
    path: PathLike, image: Image, compression: str = "zip", kind: Optional[str] = None
) -> int:
    """Write an image as OpenEXR, atomically. A spectral image (``Image(a, wavelengths=…)``)
    uses the Fichet et al. 2021 layout (``T.550,000000nm`` channels, or ``S0.`` with
    ``kind="emissive"``); an N-band image keeps its bands and attrs. ``compression``: zip,
    piz or none. Returns the bytes written."""
    return int(_specgraph.write_exr(os.fspath(path), image, compression, kind))


def node(
    type: str,
    version: int = 1,
    inputs: Optional[Mapping[str, str]] = None,
    outputs: Optional[Mapping[str, str]] = None,
    params: Optional[Mapping[str, Any]] = None,
    doc: Optional[str] = None,
) -> Callable[[Any], Any]:
    """Register a node type written in Python for graphs loaded afterwards in this process.

        @specgraph.node(type="my_gain", version=1, inputs={"image": "Image"},
                        outputs={"out": "Image"}, params={"gain": 1.0})
        def my_gain(image, gain):
            return image * gain

    ``inputs``/``outputs``: port name → type (Image, Samples, Illuminant, Sensitivity,
    LinearMap, Exposures, Table, ImageOrSamples, SamplesOrTable, Any; ``"Image?"`` = optional
    input, None when unconnected).
    ``params``: name → default; the default's type (bool, int, float, str, list) is the param's
    type, and graph params are checked against it like a built-in's (unknown or mistyped params
    are located errors). The function is called with the inputs and params as keyword
    arguments and returns the output (or a dict ``{port: value}`` for several). A class is
    instantiated with the params (its constructor may refuse them) and called with the inputs.

    The engine caches the node like a built-in: its key holds ``type``, ``version`` and the
    params, so **bump ``version`` when the code's output changes**. An exception fails that
    node only, with its traceback in the :class:`NodeError`."""

    def register(target: Any) -> Any:
        try:
            source = inspect.getsourcefile(target) or ""
        except TypeError:
            source = ""
        _specgraph._register_node(
            type,
            int(version),
            dict(inputs or {}),
            dict(outputs or {}),
            dict(params or {}),
            target,
            inspect.isclass(target),
            inspect.cleandoc(doc or target.__doc__ or ""),
            source,
        )
        return target

    return register
