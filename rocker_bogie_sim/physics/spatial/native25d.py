"""The 2.5D terrain's C (``terrain25d.c``) built stand-alone, for checks and benchmarks.

The C is compiled with the project's compiler and flags (:mod:`..bondgraph.native`) into the same
cache, named by the hash of the source, compiler and flags, and loaded with ctypes. Its batch
functions evaluate many points in one call: ``rb25_eval`` (h, h_x, h_y) and ``rb25_normal``
(h, n_x, n_y, n_z). The spatial plant includes the same file in its generated C.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..bondgraph.native import CFLAGS, cache_dir, compile_c, compiler
from .terrain25d import Terrain25D

_P = ctypes.c_void_p


def terrain25d_c() -> str:
    """The text of ``terrain25d.c`` (package data)."""
    return resources.files("rocker_bogie_sim.physics.spatial").joinpath("terrain25d.c").read_text(encoding="utf-8")


def _library() -> Path | None:
    """The compiled stand-alone terrain library (cached), or None without a working C compiler."""
    cc = compiler()
    if cc is None:
        return None
    source = "#define RB25_EXPORT 1\n" + terrain25d_c()
    digest = hashlib.sha256("\0".join((source, cc, *CFLAGS)).encode()).hexdigest()[:20]
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    lib = folder / f"terrain25d_{digest}.so"
    if lib.exists():
        return lib
    src = folder / f"terrain25d_{digest}.c"
    src.write_text(source)
    tmp = folder / f"terrain25d_{digest}.{os.getpid()}.so"
    try:
        proc = compile_c(cc, src, tmp)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        return None
    tmp.replace(lib)
    return lib


class NativeTerrain:
    """A terrain evaluated in C: ``evaluate(xs, ys)`` -> (n, 3), ``normals(xs, ys)`` -> (n, 4)."""

    def __init__(self, terrain: Terrain25D, library: Path) -> None:
        self._lib = ctypes.CDLL(str(library))
        for fn in (self._lib.rb25_eval, self._lib.rb25_normal):
            fn.argtypes = [_P, ctypes.c_long, _P, _P, _P]
            fn.restype = None
        self.data = terrain.pack()

    def _call(self, fn: Any, xs: np.ndarray, ys: np.ndarray, width: int) -> np.ndarray:
        x = np.ascontiguousarray(xs, dtype=np.float64).ravel()
        y = np.ascontiguousarray(ys, dtype=np.float64).ravel()
        if x.shape != y.shape:
            raise ValueError("xs and ys must have the same number of points")
        out = np.empty((len(x), width))
        fn(self.data.ctypes.data, len(x), x.ctypes.data, y.ctypes.data, out.ctypes.data)
        return out

    def evaluate(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """(h, dh/dx, dh/dy) at each point, shape (n, 3)."""
        return self._call(self._lib.rb25_eval, xs, ys, 3)

    def normals(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """(h, n_x, n_y, n_z) at each point, shape (n, 4)."""
        return self._call(self._lib.rb25_normal, xs, ys, 4)


def native_terrain(terrain: Terrain25D) -> NativeTerrain | None:
    """The terrain in C, or None when no C compiler works."""
    lib = _library()
    return NativeTerrain(terrain, lib) if lib is not None else None
