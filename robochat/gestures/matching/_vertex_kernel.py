"""The vertex chains' alignment compiled (optional: numba), built by :mod:`robochat.gestures.matching.jit`.

:func:`robochat.gestures.matching.vertices.align` is written so that one body runs in Python
(on lists) and compiles under numba (on arrays). Recognition never waits for the compilation:
:func:`ready` only says whether :func:`build` has finished, and until then the Python loops
serve (the same numbers; tests compare them).
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["build", "ready"]

_compiled: Callable[..., Any] | None = None
_built = threading.Event()
_lock = threading.Lock()


def build(align: Callable[..., Any]) -> Callable[..., Any] | None:
    """Compile (or load from numba's cache) ``align`` (:func:`robochat.gestures.matching.vertices.align`);
    None without numba or when it cannot compile here. Called on the JIT's background thread."""
    global _compiled
    with _lock:
        if _built.is_set():
            return _compiled
        fn = None
        try:
            from numba import njit

            fn = njit(cache=True, nogil=True)(align)
            one = np.array([0.0, 1.0])
            fn(one, np.zeros(2), np.zeros(2), one, np.zeros(2), np.zeros(2), np.full(4, np.inf), np.zeros(4, np.int64))
        except ImportError:
            fn = None
        except Exception as exc:  # noqa: BLE001 - a broken JIT must never break recognition
            warnings.warn(f"compiled vertex alignment unavailable ({exc}); using Python", stacklevel=2)
            fn = None
        _compiled = fn
        _built.set()
    return _compiled


def ready() -> Callable[..., Any] | None:
    """The compiled alignment if :func:`build` has finished with one, else None (never waits)."""
    return _compiled if _built.is_set() else None
