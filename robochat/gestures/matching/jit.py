"""Which fast-method kernel serves a recognition: the compiled one when it is ready, numpy until then.

With numba installed, the compiled kernel (:mod:`robochat.gestures.matching._kernels`) is several times
faster than the batched numpy code, but its first use in a fresh install compiles for 10-20 s
(later processes load numba's cache in a fraction of a second). Recognition must never wait
for that: a diver drawing a gesture in front of a live camera would see the robot freeze. So
:func:`kernel` never blocks. Its first call starts the compilation on a background thread and
returns None, and the numpy code serves every recognition until the compiled kernel is ready.
Both give the same results (tests compare them). When the compilation takes longer than a
moment (a real compile, not a cache load), one line on the ``robochat`` logger says so, and
another when it is done.

``robochat warmup`` (:func:`warm_up`) compiles, or loads the cache, in the foreground and
reports how long it took: run it once after installing, and on a dive the first gesture is
already served by the compiled kernel.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["WarmUp", "kernel", "state", "warm_up"]

_log = logging.getLogger(__name__)

Kernel = Callable[..., Any]

# A cache load takes a second or two on a busy machine; past this a compile runs, and the
# user is told.
NOTICE_AFTER = 3.0


def _build() -> Kernel | None:
    """Compile (or load) the kernel; None without numba or when it cannot compile here."""
    from robochat.gestures.matching import _kernels, _vertex_kernel, vertices

    _vertex_kernel.build(vertices.align)  # small: the vertex chains' alignment
    return _kernels.match()


def _numba_version() -> str | None:
    try:
        import numba
    except ImportError:
        return None
    return str(numba.__version__)


_lock = threading.Lock()
_done = threading.Event()
_thread: threading.Thread | None = None
_kernel: Kernel | None = None
_seconds: float | None = None
_noticed = False


def _compile(notify: bool) -> None:
    global _kernel, _seconds, _noticed
    t0 = time.perf_counter()
    if notify and sys.platform.startswith("linux"):
        # In the background, yield the CPU to the frame loop (Linux nices one thread by its id).
        with contextlib.suppress(AttributeError, OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)

    def notice() -> None:
        global _noticed
        if notify and not _done.is_set():
            _noticed = True
            _log.warning(
                "preparing the gesture kernels (numba compiles them on first use, 10-20 s, later loads "
                "its cache); recognition uses numpy meanwhile. `robochat warmup` does this ahead of a dive"
            )

    timer = threading.Timer(NOTICE_AFTER, notice)
    timer.daemon = True
    timer.start()
    fn: Kernel | None = None
    try:
        fn = _build()
    except Exception as exc:  # noqa: BLE001 - a broken JIT must never break recognition
        _log.warning("compiled gesture matching unavailable (%s); using numpy", exc)
    finally:
        timer.cancel()
        _kernel, _seconds = fn, time.perf_counter() - t0
        _done.set()
    if _noticed:
        _log.warning("gesture kernels %s after %.1f s", "ready" if fn is not None else "unavailable", _seconds)


def _start(notify: bool) -> None:
    global _thread
    with _lock:
        if _thread is None:
            _thread = threading.Thread(target=_compile, args=(notify,), name="robochat-jit", daemon=True)
            _thread.start()


def kernel(*, wait: bool = False, timeout: float | None = None) -> Kernel | None:
    """The compiled kernel if it is ready, else None (the caller runs the numpy code).

    Never waits unless asked: the first call starts the compilation in the background.
    ``wait=True`` waits for it (up to ``timeout`` s), for tests and :func:`warm_up`.
    """
    if _done.is_set():
        return _kernel
    _start(notify=not wait)  # whoever waits says so themselves
    if wait:
        _done.wait(timeout)
    return _kernel if _done.is_set() else None


def state() -> str:
    """``idle`` (nothing asked yet), ``compiling``, ``ready`` or ``unavailable`` (numpy only)."""
    if _done.is_set():
        return "ready" if _kernel is not None else "unavailable"
    return "compiling" if _thread is not None else "idle"


@dataclass(frozen=True)
class WarmUp:
    """What :func:`warm_up` found: the kernel's state, the seconds it waited, numba's version."""

    state: str
    seconds: float
    numba: str | None

    def describe(self) -> str:
        if self.numba is None:
            return "numba is not installed: recognition uses the numpy code (pip install 'robochat[fast]')"
        if self.state == "ready":
            return f"gesture kernels ready in {self.seconds:.1f} s (numba {self.numba}); later runs load the cache"
        if self.state == "compiling":
            return f"gesture kernels still compiling after {self.seconds:.1f} s (numba {self.numba})"
        return f"gesture kernels unavailable with numba {self.numba}: recognition uses the numpy code"

    def to_json(self) -> dict[str, Any]:
        return {"state": self.state, "seconds": round(self.seconds, 3), "numba": self.numba}


def warm_up(timeout: float | None = None) -> WarmUp:
    """Compile (or load) the kernel now, waiting up to ``timeout`` s; see the module docstring."""
    t0 = time.perf_counter()
    kernel(wait=True, timeout=timeout)
    return WarmUp(state=state(), seconds=time.perf_counter() - t0, numba=_numba_version())
