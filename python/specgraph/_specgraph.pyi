"""Type stub of the extension module (src/lib.rs). The public API is ``specgraph`` itself;
these are the native pieces it wraps."""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

__version__: str

class Owner:
    """Keeps an engine value alive for the numpy arrays viewing it (an array's ``.base``)."""

class RunResult:
    def get(self, key: str) -> Any: ...
    def buffer_address(self, key: str) -> Optional[int]: ...
    def stats(self) -> List[Dict[str, Any]]: ...
    def stats_json(self) -> str: ...
    @property
    def total_ms(self) -> float: ...
    def failures(self) -> List[Tuple[str, str, str, str]]: ...
    def messages(self) -> List[Tuple[str, str, str]]: ...
    def keys(self) -> List[str]: ...

class Graph:
    def __init__(self, path: str, plugins: Sequence[str] = ...) -> None: ...
    def set(self, key: str, value: Any) -> None: ...
    def reset(self) -> None: ...
    @property
    def path(self) -> str: ...
    @property
    def node_ids(self) -> List[str]: ...
    @property
    def node_types(self) -> List[Tuple[str, str]]: ...
    def run(
        self,
        cache: Union[None, bool, str] = None,
        threads: Optional[int] = None,
        targets: Sequence[str] = ...,
        progress: Optional[Callable[[Dict[str, Any], int, int], Any]] = None,
        checked: bool = False,
        local_cache: Optional[str] = None,
        cache_size: Union[None, str, int] = None,
        no_cache: bool = False,
    ) -> RunResult: ...

def nodes(plugins: Sequence[str] = ...) -> List[Dict[str, Any]]: ...
def read_exr(path: str) -> Any: ...
def write_exr(path: str, image: Any, compression: str = "zip", kind: Optional[str] = None) -> int: ...
def _register_node(
    type_name: str,
    version: int,
    inputs: Dict[str, str],
    outputs: Dict[str, str],
    params: Dict[str, Any],
    target: Any,
    is_class: bool,
    doc: str,
    source: str,
) -> None: ...
def _relight(
    source: Any,
    illuminant: str,
    display: str,
    transfer: str,
    observer: str,
    gamut: str,
    adaptation: str,
    y_white: float,
    encoding: str,
    reconstruction: Any,
    base_dir: str,
) -> Tuple[np.ndarray, List[str], int]: ...
def _bench_handover(w: int, h: int, c: int, reps: int) -> Tuple[float, float]: ...
