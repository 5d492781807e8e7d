"""The array types of specgraph values: numpy arrays that know their channels.

Every type is an ``numpy.ndarray`` subclass, so it works anywhere an array does; the extra
attributes travel through numpy operations (``image * 2`` is still an ``Image`` with the same
channels), which is how a Python node's output keeps its input's layout.

Arrays handed out by the engine are *read-only views of the engine's buffers* (no copy); the
buffer stays alive as long as any array viewing it. Use ``numpy.array(x)`` for a writeable copy.
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

__all__ = ["Image", "Samples", "Spectrum", "Sensitivity", "Matrix"]


def _grid_layout(wavelengths: Sequence[float]) -> str:
    wl = np.asarray(wavelengths, dtype=np.float64)
    if wl.ndim != 1 or wl.size < 2:
        raise ValueError("wavelengths must be a 1-D list of at least two values (nm)")
    step = (wl[-1] - wl[0]) / (wl.size - 1)
    if step <= 0 or np.max(np.abs(wl - (wl[0] + step * np.arange(wl.size)))) > 1e-6 * step:
        raise ValueError("wavelengths must be increasing and uniformly spaced (a specgraph grid)")
    return json.dumps({"Spectral": {"start": float(wl[0]), "end": float(wl[-1]), "step": float(step)}})


def _layout(
    n: int,
    channels: Optional[Sequence[str]],
    wavelengths: Optional[Sequence[float]],
    camera: Optional[str] = None,
    space: Optional[str] = None,
    encoded: bool = False,
) -> str:
    if wavelengths is not None:
        layout = _grid_layout(wavelengths)
        if len(wavelengths) != n:
            raise ValueError(f"{len(wavelengths)} wavelengths for {n} channels")
        return layout
    if camera is not None:
        if n != 3:
            raise ValueError(f"camera RGB has 3 channels, not {n}")
        return json.dumps({"CameraRgb": {"camera": camera}})
    if space is not None:
        if n != 3:
            raise ValueError(f"display RGB has 3 channels, not {n}")
        return json.dumps({"DisplayRgb": {"space": space, "encoded": encoded}})
    if channels is not None:
        if len(channels) != n:
            raise ValueError(f"{len(channels)} channel names for {n} channels")
        return json.dumps({"Named": list(channels)})
    if n == 1:
        return json.dumps("Mask")
    return json.dumps({"Named": [f"c{i}" for i in range(n)]})


class _Value(np.ndarray):
    """Shared machinery: ``_sg_meta`` (layout JSON, names, attrs) follows numpy operations."""

    _sg_kind: Optional[str] = None
    _sg_meta: Dict[str, Any]

    def __array_finalize__(self, obj: Any) -> None:
        meta = getattr(obj, "_sg_meta", None)
        self._sg_meta = dict(meta) if meta is not None else {}

    @property
    def layout(self) -> Any:
        """The engine's channel layout (as parsed JSON)."""
        j = self._sg_meta.get("layout")
        return json.loads(j) if j else None

    @property
    def attrs(self) -> Dict[str, str]:
        """Metadata that travels with the value (e.g. an image's reconstruction matrix)."""
        return dict(self._sg_meta.get("attrs") or {})


class Image(_Value):
    """An image, ``H×W×C`` float32, with ``.channels`` and (spectral or band images)
    ``.wavelengths``.

    ``Image(array, channels=[...])``, ``Image(array, wavelengths=[...])`` (spectral),
    ``Image(array, camera="nikon_d5100")`` (camera RGB), ``Image(array, like=other)`` (same
    layout and attrs as another image).
    """

    _sg_kind = "image"

    def __new__(
        cls,
        array: Any,
        *,
        channels: Optional[Sequence[str]] = None,
        wavelengths: Optional[Sequence[float]] = None,
        camera: Optional[str] = None,
        space: Optional[str] = None,
        encoded: bool = False,
        like: Optional["Image"] = None,
        attrs: Optional[Dict[str, str]] = None,
    ) -> "Image":
        a = np.asarray(array)
        if a.ndim == 2:
            a = a[:, :, None]
        if a.ndim != 3:
            raise ValueError(f"an image is H×W×C, got shape {a.shape}")
        obj = a.view(cls)
        if like is not None:
            obj._sg_meta = dict(like._sg_meta)
            if attrs is not None:
                obj._sg_meta["attrs"] = dict(attrs)
            return obj
        obj._sg_meta = {
            "layout": _layout(a.shape[2], channels, wavelengths, camera, space, encoded),
            "attrs": dict(attrs or {}),
        }
        return obj

    @property
    def channels(self) -> Optional[List[str]]:
        """Channel names (``R, G, B``, band names, ``T.550,000000nm``-style for spectral)."""
        names = self._sg_meta.get("channels")
        if names is None:
            lay = self.layout
            if isinstance(lay, dict) and "Named" in lay:
                names = lay["Named"]
        if names is not None and self.ndim == 3 and self.shape[-1] == len(names):
            return list(names)
        return None

    @property
    def wavelengths(self) -> Optional[np.ndarray]:
        """Wavelengths in nm of a spectral image's samples, or a band image's band centres."""
        wl = self._sg_meta.get("wavelengths")
        if wl is None:
            lay = self.layout
            if isinstance(lay, dict) and "Spectral" in lay:
                g = lay["Spectral"]
                n = int(round((g["end"] - g["start"]) / g["step"])) + 1
                wl = [g["start"] + i * g["step"] for i in range(n)]
        if wl is not None and self.ndim == 3 and self.shape[-1] == len(wl):
            return np.asarray(wl, dtype=np.float64)
        return None


class Samples(_Value):
    """Named vectors sharing one layout (reflectance spectra, their band values, their XYZ):
    ``N×C`` float64 with ``.names`` (one per row), ``.channels`` and ``.wavelengths``."""

    _sg_kind = "samples"

    def __new__(
        cls,
        array: Any,
        names: Sequence[str],
        *,
        channels: Optional[Sequence[str]] = None,
        wavelengths: Optional[Sequence[float]] = None,
        like: Optional["Samples"] = None,
    ) -> "Samples":
        a = np.asarray(array, dtype=np.float64)
        if a.ndim != 2:
            raise ValueError(f"a sample set is N×C, got shape {a.shape}")
        if len(names) != a.shape[0]:
            raise ValueError(f"{len(names)} names for {a.shape[0]} rows")
        obj = a.view(cls)
        if like is not None:
            obj._sg_meta = dict(like._sg_meta)
        else:
            obj._sg_meta = {"layout": _layout(a.shape[1], channels, wavelengths), "attrs": {}}
        obj._sg_meta["names"] = list(names)
        return obj

    @property
    def names(self) -> List[str]:
        return list(self._sg_meta.get("names") or [])

    @property
    def channels(self) -> Optional[List[str]]:
        names = self._sg_meta.get("channels")
        if names is None:
            lay = self.layout
            if isinstance(lay, dict) and "Named" in lay:
                names = lay["Named"]
        return list(names) if names is not None else None

    @property
    def wavelengths(self) -> Optional[np.ndarray]:
        wl = self._sg_meta.get("wavelengths")
        return None if wl is None else np.asarray(wl, dtype=np.float64)

    def row(self, name: str) -> np.ndarray:
        """The row named ``name``."""
        return np.asarray(self)[self.names.index(name)]


class Spectrum(_Value):
    """One spectral power distribution E(λ) (an illuminant): 1-D float64 with
    ``.wavelengths`` and ``.name``."""

    _sg_kind = "spectrum"

    def __new__(cls, values: Any, wavelengths: Sequence[float], name: str = "") -> "Spectrum":
        a = np.asarray(values, dtype=np.float64)
        if a.ndim != 1 or a.size != len(wavelengths):
            raise ValueError(f"{a.size} values for {len(wavelengths)} wavelengths")
        obj = a.view(cls)
        obj._sg_meta = {"layout": _grid_layout(wavelengths), "name": name}
        return obj

    @property
    def name(self) -> str:
        return str(self._sg_meta.get("name") or "")

    @property
    def wavelengths(self) -> np.ndarray:
        wl = self._sg_meta.get("wavelengths")
        if wl is None:
            g = json.loads(self._sg_meta["layout"])["Spectral"]
            n = int(round((g["end"] - g["start"]) / g["step"])) + 1
            wl = [g["start"] + i * g["step"] for i in range(n)]
        return np.asarray(wl, dtype=np.float64)


class Sensitivity(_Value):
    """A C×L camera (C = 3) or virtual-camera (C = N bands) sensitivity, float64, with
    ``.channels`` and ``.wavelengths`` (the L samples)."""

    _sg_kind = "sensitivity"

    @property
    def channels(self) -> Optional[List[str]]:
        c = self._sg_meta.get("channels")
        return list(c) if c is not None else None

    @property
    def wavelengths(self) -> np.ndarray:
        return np.asarray(self._sg_meta.get("grid_wavelengths") or [], dtype=np.float64)


class Matrix(_Value):
    """A per-vector linear map ``y = M x`` (a Wiener matrix, a CMF projection), float64
    rows × cols, with ``.input_channels`` / ``.output_channels`` and their wavelengths."""

    _sg_kind = "matrix"

    @property
    def input_channels(self) -> Optional[List[str]]:
        c = self._sg_meta.get("input_channels")
        return list(c) if c is not None else None

    @property
    def output_channels(self) -> Optional[List[str]]:
        c = self._sg_meta.get("output_channels")
        return list(c) if c is not None else None

    @property
    def output_wavelengths(self) -> Optional[np.ndarray]:
        wl = self._sg_meta.get("output_wavelengths")
        return None if wl is None else np.asarray(wl, dtype=np.float64)


_KINDS = {
    "image": Image,
    "samples": Samples,
    "spectrum": Spectrum,
    "sensitivity": Sensitivity,
    "matrix": Matrix,
}


def _from_engine(kind: str, data: Any, meta: Dict[str, Any]) -> Any:
    """Wrap an engine value (called by the extension module): a view, never a copy."""
    cls = _KINDS.get(kind)
    if cls is None:
        # Exposures: a list of dicts with read-only code arrays.
        return {"camera": meta.get("camera"), "exposures": data}
    obj = data.view(cls)
    obj._sg_meta = meta
    return obj
