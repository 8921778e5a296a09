"""Observations: the image positions of the two gesture cards over time.

Native file format (used by every tool and test): CSV with header ``t,marker,x,y``; t in
seconds, marker an integer id, x and y in image pixels. A dataset is a folder
``<root>/<user>/<gesture>/<sample>.csv``; gesture folders whose name starts with ``_``
(such as ``_noise``) hold non-gestures.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robochat.errors import DataFileError, SourceError
from robochat.fileio import atomic_write, read_text, strict_float

__all__ = [
    "CSV_HEADER",
    "MAX_COORDINATE",
    "MAX_TIME",
    "Observation",
    "Sample",
    "in_range",
    "iter_dataset",
    "read_csv",
    "write_csv",
]

CSV_HEADER = ("t", "marker", "x", "y")


@dataclass(frozen=True, eq=False)
class Observation:
    """Positions of the gesture cards over time.

    ``points`` has shape (N, 4): columns t (s), marker id, x (px), y (px), rows in file
    order. ``side`` optionally maps a marker id to its apparent side length in pixels (the
    vision front end knows it; a CSV does not), used to express size in card units.
    """

    points: np.ndarray
    side: dict[int, float] = field(default_factory=dict)

    @property
    def markers(self) -> list[int]:
        return sorted({int(m) for m in self.points[:, 1]}) if len(self.points) else []

    def track(self, marker: int) -> np.ndarray:
        """Shape (M, 3): t, x, y of one marker, sorted by time (stable)."""
        rows = self.points[self.points[:, 1] == marker]
        order = np.argsort(rows[:, 0], kind="stable")
        return rows[order][:, [0, 2, 3]]

    @classmethod
    def from_tracks(cls, tracks: dict[int, np.ndarray], side: dict[int, float] | None = None) -> Observation:
        """Build from ``{marker: array (M, 3) of t, x, y}``."""
        parts = []
        for marker, arr in tracks.items():
            a = np.asarray(arr, dtype=float).reshape(-1, 3)
            parts.append(np.column_stack([a[:, 0], np.full(len(a), float(marker)), a[:, 1], a[:, 2]]))
        pts = np.concatenate(parts) if parts else np.zeros((0, 4))
        pts = pts[np.argsort(pts[:, 0], kind="stable")]
        return cls(points=pts, side=dict(side or {}))

    @property
    def duration(self) -> float:
        return float(self.points[:, 0].max() - self.points[:, 0].min()) if len(self.points) else 0.0


@dataclass(frozen=True)
class Sample:
    """One file of a dataset: who drew what."""

    user: str
    gesture: str
    path: Path
    observation: Observation

    @property
    def is_gesture(self) -> bool:
        """False for the non-gesture folders (names starting with ``_``)."""
        return not self.gesture.startswith("_")


#: The largest |x| or |y| a file may give, in pixels: far beyond any camera's frame, and small
#: enough that the squared distances of the matching stay finite.
MAX_COORDINATE = 1e6
#: The largest |t| a file may give, in seconds: a Unix time fits, and float64 still resolves
#: microseconds there.
MAX_TIME = 1e10


def in_range(t: float, x: float, y: float) -> bool:
    """Whether one row's time and position are finite and within :data:`MAX_TIME` and
    :data:`MAX_COORDINATE`."""
    return (
        math.isfinite(t) and math.isfinite(x) and math.isfinite(y)
        and abs(t) <= MAX_TIME and abs(x) <= MAX_COORDINATE and abs(y) <= MAX_COORDINATE
    )  # fmt: skip


def _parse_rows(text: str, name: str) -> np.ndarray:
    reader = csv.reader(io.StringIO(text))
    try:
        header = next(reader)
    except StopIteration:
        raise DataFileError("empty file; expected the header t,marker,x,y", path=name, line=1) from None
    if tuple(h.strip().lower() for h in header) != CSV_HEADER:
        raise DataFileError(f"header is {','.join(header)!r}; expected t,marker,x,y", path=name, line=1)
    rows: list[tuple[float, float, float, float]] = []
    for lineno, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 4:
            raise DataFileError(f"{len(row)} fields; expected 4 (t,marker,x,y)", path=name, line=lineno)
        try:
            t, x, y = strict_float(row[0]), strict_float(row[2]), strict_float(row[3])
            cell = row[1].strip()
            # ASCII digits, and few of them: int() refuses 4301 digits, float() overflows at 309
            if not (cell.isascii() and 0 < len(cell.lstrip("+-")) <= 9):
                raise ValueError
            marker = int(cell)
        except ValueError:
            raise DataFileError(
                f"cannot read {','.join(row)[:80]!r}; expected numbers t,x,y and an integer marker (at most 9 digits)",
                path=name,
                line=lineno,
            ) from None
        if not all(math.isfinite(v) for v in (t, x, y)):
            raise DataFileError("t, x and y must be finite numbers", path=name, line=lineno)
        if not in_range(t, x, y):
            raise DataFileError(
                f"t {t:g}, x {x:g}, y {y:g} out of range: |t| must be at most {MAX_TIME:g} s and |x|, |y| "
                f"at most {MAX_COORDINATE:g} pixels",
                path=name,
                line=lineno,
            )
        rows.append((t, float(marker), x, y))
    return np.array(rows, dtype=float).reshape(-1, 4)


def read_csv(path: str | Path) -> Observation:
    """Read an observation CSV. Raises :class:`DataFileError` naming the file and line."""
    p = Path(path)
    text = read_text(p, "the observation")
    return Observation(points=_parse_rows(text, str(p)))


def write_csv(obs: Observation, path: str | Path) -> None:
    """Write an observation as CSV (``t,marker,x,y``) atomically, creating parent folders."""
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SourceError(f"{p}: cannot write: cannot make the folder {p.parent} ({exc.strerror or exc})") from exc
    with atomic_write(p) as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(CSV_HEADER)
        for t, m, x, y in obs.points:
            w.writerow([f"{t:.6f}", int(m), f"{x:.3f}", f"{y:.3f}"])


def iter_dataset(root: str | Path) -> Iterator[Sample]:
    """Yield every ``<root>/<user>/<gesture>/<sample>.csv`` in sorted order."""
    r = Path(root)
    if not r.is_dir():
        raise SourceError(f"{r}: not a folder (expected <root>/<user>/<gesture>/<sample>.csv)")
    for user in sorted(p for p in r.iterdir() if p.is_dir()):
        for gesture in sorted(p for p in user.iterdir() if p.is_dir()):
            for f in sorted(gesture.glob("*.csv")):
                yield Sample(user.name, gesture.name, f, read_csv(f))
