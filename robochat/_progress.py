"""One progress display for long work (training, evaluation, the protocol, watch, demo, render):
a tqdm bar on stderr, silent unless stderr is a terminal (or a caller asks for it)."""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

from tqdm import tqdm

__all__ = ["FrameProgress", "elapsed", "progress_bar"]


def progress_bar(
    total: int | None = None,
    desc: str = "",
    *,
    enabled: bool | None = None,
    unit: str = "it",
    file: TextIO | None = None,
) -> tqdm:
    """A tqdm bar on ``file`` (default stderr). ``enabled``: None draws only on a terminal,
    so logs, pipes and CI stay clean; False never draws (the bar still counts)."""
    stream = file if file is not None else sys.stderr
    if enabled is None:
        enabled = bool(getattr(stream, "isatty", lambda: False)())
    return tqdm(total=total, desc=desc, unit=unit, file=stream, disable=not enabled, dynamic_ncols=True,
                mininterval=0.1, leave=True)  # fmt: skip


class FrameProgress:
    """The ``progress(i, n, t)`` callback of the frame loops (watch, demo, record) as a tqdm
    bar: ``i`` frames done of ``n`` (None for a camera), ``t`` the source time in seconds."""

    def __init__(self, desc: str, *, enabled: bool | None = None, file: TextIO | None = None) -> None:
        self.bar = progress_bar(None, desc, enabled=enabled, unit="frame", file=file)

    def __call__(self, i: int, n: int | None, t: float | None = None) -> None:
        bar = self.bar
        if n and bar.total != n:
            bar.total = n
        if t is not None:
            bar.set_postfix_str(f"{t:.1f} s of source", refresh=False)
        if i > bar.n:
            bar.update(i - bar.n)

    def close(self) -> None:
        self.bar.close()


@contextmanager
def elapsed(desc: str, *, enabled: bool | None = None, file: TextIO | None = None) -> Iterator[None]:
    """For work that cannot count its steps (training): the time it has taken so far, redrawn
    every half second by a background thread, in the same display and on the same terms."""
    bar = progress_bar(None, desc, enabled=enabled, file=file)
    bar.bar_format = "{desc}: {elapsed}"
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(0.5):
            bar.refresh()

    ticker = threading.Thread(target=tick, name="robochat-progress", daemon=True)
    if not bar.disable:
        ticker.start()
    try:
        yield
    finally:
        stop.set()
        if ticker.is_alive():
            ticker.join()
        bar.close()
