"""Import real gesture data into the native dataset layout ``<out>/<user>/<gesture>/<sample>.csv``.

Two sources (see docs/gestures-data.md):

* :func:`import_dollar_xml`: the $1 unistroke logs (Wobbrock et al., UIST 2007), one
  ``<Gesture Name=.. Subject=.. Speed=..>`` with ``<Point X Y T>`` per file, T in ms.
* :func:`import_midair_json`: mid-air trajectories in the unified JSON of Ousmer et al.
  (ISS 2020), a ``strokes`` list of ``{x, y, z, t}`` per file, projected onto x-y; a folder
  or a ``.tar.xz`` archive (unpacked into a temporary folder, removed afterwards).

The pen or hand becomes the free marker (id 1); a static origin marker (id 0) is added at
the centre of the gesture's bounding box, sampled at the same instants, so the files look
like what the camera front end writes (the origin card has the smallest covariance).
"""

from __future__ import annotations

import json
import math
import re
import tarfile
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robochat.errors import DataFileError, SourceError
from robochat.gestures.observation import Observation, write_csv

__all__ = [
    "FREE_MARKER",
    "ORIGIN_MARKER",
    "ImportSummary",
    "import_dollar_xml",
    "import_midair_json",
    "stroke_observation",
]

ORIGIN_MARKER = 0
FREE_MARKER = 1


@dataclass(frozen=True)
class ImportSummary:
    """What an import wrote: counts, and the files whose time stamps needed repair."""

    out: Path
    samples: int
    users: tuple[str, ...]
    gestures: tuple[str, ...]
    repaired: tuple[str, ...] = ()

    def describe(self) -> str:
        text = (
            f"{self.samples} samples of {len(self.gestures)} gestures by {len(self.users)} users "
            f"written to {self.out}"
        )
        if self.repaired:
            text += (
                f"; {len(self.repaired)} files had unordered or repeated time stamps"
                " (sorted, deduplicated)"
            )
        return text


def stroke_observation(t: np.ndarray, xy: np.ndarray, name: str) -> tuple[Observation, bool]:
    """Free-marker stroke (t shape (n,), s; xy shape (n, 2), px) plus a static origin marker.

    Returns the observation and whether time stamps had to be sorted or deduplicated
    (the first sample of a repeated time stamp is kept).
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(t) == 0:
        raise DataFileError("no points", path=name)
    if not (np.isfinite(t).all() and np.isfinite(xy).all()):
        raise DataFileError("a coordinate or time stamp is not a finite number", path=name)
    repaired = bool(np.any(np.diff(t) <= 0))
    if repaired:
        order = np.argsort(t, kind="stable")
        t, xy = t[order], xy[order]
        keep = np.concatenate([[True], np.diff(t) > 0])
        t, xy = t[keep], xy[keep]
    t = t - t[0]
    centre = (xy.min(axis=0) + xy.max(axis=0)) / 2.0
    obs = Observation.from_tracks(
        {ORIGIN_MARKER: np.column_stack([t, np.repeat(centre[None, :], len(t), axis=0)]),
         FREE_MARKER: np.column_stack([t, xy])}
    )
    return obs, repaired


def _clean_name(text: str) -> str:
    """A folder-safe gesture/user/sample name."""
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", text.strip()).strip("._")
    return name or "unnamed"


class _Writer:
    """Writes samples, never overwriting a sample written by the same import."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.used: set[Path] = set()
        self.users: set[str] = set()
        self.gestures: set[str] = set()
        self.repaired: list[str] = []
        self.count = 0

    def write(self, obs: Observation, user: str, gesture: str, sample: str) -> None:
        base = self.out / _clean_name(user) / _clean_name(gesture)
        path = base / f"{_clean_name(sample)}.csv"
        k = 2
        while path in self.used:
            path = base / f"{_clean_name(sample)}_{k}.csv"
            k += 1
        self.used.add(path)
        write_csv(obs, path)
        self.users.add(_clean_name(user))
        self.gestures.add(_clean_name(gesture))
        self.count += 1

    def summary(self) -> ImportSummary:
        if self.count == 0:
            raise SourceError(f"{self.out}: nothing imported (no data files found in the source)")
        users, gestures = tuple(sorted(self.users)), tuple(sorted(self.gestures))
        return ImportSummary(self.out, self.count, users, gestures, tuple(self.repaired))


def _files(src: Path, suffix: str) -> list[Path]:
    if not src.exists():
        raise SourceError(f"{src}: no such file or folder")
    if src.is_file():
        return [src]
    return sorted(p for p in src.rglob(f"*{suffix}") if p.is_file())


# --- $1 unistroke logs ------------------------------------------------------------------


def _dollar_points(path: Path) -> tuple[dict[str, str], np.ndarray]:
    try:
        root = ET.fromstring(path.read_bytes())
    except ET.ParseError as exc:
        raise DataFileError(f"not well-formed XML ({exc})", path=str(path), line=exc.position[0]) from None
    except OSError as exc:
        raise SourceError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    if root.tag != "Gesture":
        raise DataFileError(f"root element is <{root.tag}>; expected <Gesture>", path=str(path))
    rows = []
    for i, p in enumerate(root.iter("Point"), start=1):
        try:
            rows.append((float(p.attrib["T"]), float(p.attrib["X"]), float(p.attrib["Y"])))
        except KeyError as exc:
            raise DataFileError(
                f"<Point> {i} has no {exc.args[0]} attribute; expected X, Y, T", path=str(path)
            ) from None
        except ValueError:
            raise DataFileError(f"<Point> {i} has a non-numeric X, Y or T", path=str(path)) from None
    if not rows:
        raise DataFileError("no <Point> elements; expected <Point X Y T>", path=str(path))
    return dict(root.attrib), np.asarray(rows)


def import_dollar_xml(src: str | Path, out: str | Path, *, by_speed: bool = True) -> ImportSummary:
    """Import $1 logs (a file, a subject folder or the whole ``xml_logs`` tree).

    User = ``s<subject>-<speed>`` (e.g. ``s02-medium``) when ``by_speed``, as the $1 paper
    treats each subject's speed as its own group; else ``s<subject>``. The subject and
    speed come from the ``Subject``/``Speed`` attributes (the folder names when absent).
    Gesture = ``Name`` without its trailing digits (``triangle01`` -> ``triangle``);
    sample = those digits. T (ms, arbitrary origin) becomes seconds from the first point;
    X and Y stay screen pixels (y down, like image pixels).
    """
    writer = _Writer(out)
    for path in _files(Path(src), ".xml"):
        attrs, rows = _dollar_points(path)
        name = attrs.get("Name") or path.stem
        m = re.fullmatch(r"(.*?)(\d*)", name)
        gesture, number = (m.group(1), m.group(2)) if m else (name, "")
        if not gesture:
            raise DataFileError(f"gesture Name {name!r} has no letters", path=str(path))
        subject = attrs.get("Subject") or path.parent.parent.name
        speed = attrs.get("Speed") or path.parent.name
        subject = f"s{int(subject):02d}" if subject.isdigit() else subject
        user = f"{subject}-{speed}" if by_speed else subject
        obs, repaired = stroke_observation(rows[:, 0] / 1000.0, rows[:, 1:], str(path))
        if repaired:
            writer.repaired.append(str(path))
        writer.write(obs, user, gesture, number or path.stem)
    return writer.summary()


# --- mid-air JSON -------------------------------------------------------------------------


def _json_files(src: Path) -> Iterator[tuple[Path, str]]:
    """(file, name for messages) of the JSON files of a folder, a file or a ``.tar.xz`` archive."""
    if src.is_file() and (src.name.endswith((".tar.xz", ".tar.gz", ".tgz", ".tar"))):
        with tempfile.TemporaryDirectory(prefix="robochat-import-") as tmp:
            try:
                with tarfile.open(src) as tar:
                    if hasattr(tarfile, "data_filter"):
                        tar.extractall(tmp, filter="data")
                    else:  # Python < 3.11.4: no extraction filters; refuse unsafe members ourselves
                        for m in tar.getmembers():
                            if m.name.startswith(("/", "\\")) or ".." in Path(m.name).parts or not (
                                m.isfile() or m.isdir()
                            ):
                                raise DataFileError(f"unsafe archive member {m.name!r}", path=str(src))
                        tar.extractall(tmp)
            except (tarfile.TarError, EOFError) as exc:
                raise DataFileError(f"not a readable tar archive ({exc})", path=str(src)) from None
            except OSError as exc:
                raise SourceError(f"{src}: cannot unpack ({exc.strerror or exc})") from exc
            for f in _files(Path(tmp), ".json"):
                yield f, f"{src}[{f.relative_to(tmp).as_posix()}]"
        return
    for f in _files(src, ".json"):
        yield f, str(f)


def _midair_points(label: str, data: object, joint: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(data, dict):
        raise DataFileError("top level is not a JSON object; expected {\"strokes\": [...]}", path=label)
    strokes = data.get("strokes")
    if strokes is None and isinstance(data.get("paths"), dict):
        # SHREC2019 keeps one path per joint: paths.<Joint>.strokes
        strokes = (data["paths"].get(joint) or {}).get("strokes")
    if not isinstance(strokes, list) or not strokes:
        raise DataFileError("no 'strokes' list of {x, y, z, t} points", path=label)
    rows = []
    for i, p in enumerate(strokes):
        if not isinstance(p, dict):
            raise DataFileError(f"stroke point {i} is not an object; expected {{x, y, z, t}}", path=label)
        try:
            rows.append((float(p["t"]), float(p["x"]), float(p["y"])))
        except KeyError as exc:
            raise DataFileError(
                f"stroke point {i} has no {exc.args[0]!r}; expected x, y, t", path=label
            ) from None
        except (TypeError, ValueError):
            raise DataFileError(f"stroke point {i} has a non-numeric x, y or t", path=label) from None
    arr = np.asarray(rows)
    return arr[:, 0], arr[:, 1:]


def _midair_gesture(stem: str, name: object) -> str:
    """Class name: from ``<letters...><digits>`` file names (consistent in 3DTCGS, whose
    ``name`` fields mix ``curly-braket-left`` and ``curly-bracket-left``), else from ``name``."""
    m = re.fullmatch(r"([A-Za-z][A-Za-z0-9]*?)\d+", stem)
    if m:
        return m.group(1).lower()
    if name not in (None, ""):
        return re.sub(r"[^a-z0-9_]+", "", str(name).lower()) or stem
    return stem


def import_midair_json(
    src: str | Path, out: str | Path, *, scale: float | None = None, joint: str = "Palm"
) -> ImportSummary:
    """Import mid-air JSON trajectories (a folder, one file, or a ``.tar.xz`` archive).

    The trajectory is projected onto x-y with y flipped (sensor y points up, image y down,
    so the picture keeps its handedness). ``scale`` multiplies x and y; by default metres
    (all |x|, |y| < 5) become millimetres and anything else is kept, so 1 "pixel" = 1 mm.
    Times: seconds when the median step is below 1, else milliseconds (3DTCGS uses epoch
    ms, 3DMadLabSD ms from the start, SHREC2019 s); they are re-based to start at 0.
    User = ``u<subject>`` from the ``subject`` field (the parent folder's name when absent);
    gesture = the file name without its trailing digits, lower-cased (``squarebraketleft1``
    -> ``squarebraketleft``) when it is letters then digits, else the ``name`` field
    lower-cased without punctuation (3DMadLabSD's ``5-1-8.json`` -> ``5``); sample = file name.
    """
    writer = _Writer(out)
    for path, label in _json_files(Path(src)):
        try:
            data = json.loads(path.read_text(encoding="utf-8-sig"))
        except json.JSONDecodeError as exc:
            raise DataFileError(f"not valid JSON ({exc.msg})", path=label, line=exc.lineno) from None
        except UnicodeDecodeError as exc:
            raise DataFileError(f"not UTF-8 text ({exc.reason})", path=label) from None
        except OSError as exc:
            raise SourceError(f"{label}: cannot read ({exc.strerror or exc})") from exc
        t, xy = _midair_points(label, data, joint)
        steps = np.diff(t)
        if len(steps) and np.median(np.abs(steps)) >= 1.0:
            t = t / 1000.0
        factor = scale if scale is not None else (1000.0 if np.abs(xy).max(initial=0.0) < 5.0 else 1.0)
        xy = np.column_stack([xy[:, 0], -xy[:, 1]]) * factor
        assert isinstance(data, dict)
        gesture = _midair_gesture(path.stem, data.get("name"))
        subject = data.get("subject")
        if subject is None or str(subject) == "":
            user = path.parent.name
        elif isinstance(subject, int | float) and math.isfinite(subject) or str(subject).isdigit():
            user = f"u{int(subject):02d}"
        else:
            user = str(subject)
        obs, repaired = stroke_observation(t, xy, label)
        if repaired:
            writer.repaired.append(label)
        writer.write(obs, user, gesture, path.stem)
    return writer.summary()
