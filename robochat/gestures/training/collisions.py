"""Which of a diver's gestures collide: the pairs their samples put close together (issue 24).

``robochat gestures check DB [DIR]`` and every enrolment report them. The measurement, for one
sample ``s`` of gesture ``g`` (docs/gestures.md, "Collisions"):

- its *own distance* ``d_g(s)``: the recogniser's error of ``s`` against the references of
  ``g`` (the best window, the best reference, the best variant), with the reference enrolled
  from ``s`` itself left out (leave one out: a sample always matches itself);
- its *distance to* another gesture ``h``: the same error against the references of ``h``;
- its *margin to* ``h``: ``d_h(s) / d_g(s)``. Above 1 the sample's own gesture wins by that
  factor; at or below 1 the sample already matches ``h`` as well or better (it would be read
  as ``h``, or refused).

The *margin of a pair* ``{g, h}`` is the least margin of the diver's samples of ``g`` to ``h``
and of ``h`` to ``g``: how far apart this diver keeps the two at worst. A pair is flagged below
:data:`WARN`; one at or below 1 collides. Without the diver's samples, the samples are the
database's enrolled references (each left out in turn), else all its references.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

import numpy as np

from robochat.errors import InputError
from robochat.gestures.database import GestureDatabase, Reference
from robochat.gestures.observation import Observation
from robochat.gestures.prepare.preprocess import Prepared
from robochat.gestures.recognizer import Recognizer

__all__ = [
    "WARN",
    "Closeness",
    "CollisionReport",
    "PairMargin",
    "SampleMargin",
    "check_collisions",
    "enrolled_source",
    "measure_samples",
    "render_collisions",
]

#: A pair whose margin is below this is flagged: the margin under which the diver's other
#: drawings of the pair start being refused or confused (benchmarks/enrolment.py measures it).
WARN = 1.5

#: Where an enrolled reference came from: ``enrol:<diver>/<gesture>/<file>``.
_ENROLLED = "enrol:"


class Closeness(Enum):
    """How close a pair of gestures is for this diver."""

    COLLIDES = "collides"
    """Margin at most 1: a sample of one already matches the other as well or better."""
    CLOSE = "close"
    """Margin under :data:`WARN`: the two are told apart, but by little."""
    CLEAR = "clear"
    """Margin at least :data:`WARN`."""


@dataclass(frozen=True)
class SampleMargin:
    """One sample measured: its distance to each gesture of the database (``distances``,
    ``(gesture, error)`` in the database's order; its own gesture's with its own reference
    left out)."""

    source: str
    gesture: str
    distances: tuple[tuple[str, float], ...]

    def distance(self, gesture: str) -> float:
        return dict(self.distances).get(gesture, math.inf)

    @property
    def own(self) -> float:
        """The own distance ``d_g(s)``."""
        return self.distance(self.gesture)

    @property
    def rival(self) -> str:
        """The nearest other gesture."""
        return min((d, h) for h, d in self.distances if h != self.gesture)[1]

    @property
    def rival_distance(self) -> float:
        return self.distance(self.rival)

    def margin_to(self, gesture: str) -> float:
        """``d_h(s) / d_g(s)`` (inf for an exact own match)."""
        return _ratio(self.distance(gesture), self.own)

    @property
    def margin(self) -> float:
        """The margin to the nearest other gesture."""
        return self.margin_to(self.rival)


@dataclass(frozen=True)
class PairMargin:
    """Two gestures and how far apart the diver's samples keep them at worst."""

    first: str  # the gesture of the sample that sets the margin (the one to draw apart)
    second: str
    margin: float
    sample: str  # that sample's source
    samples: int  # the samples of both gestures measured
    under: int  # how many of them are under WARN to the other gesture of the pair
    closeness: Closeness

    def to_json(self) -> dict[str, Any]:
        return {
            "first": self.first,
            "second": self.second,
            "margin": _num(self.margin),
            "closeness": self.closeness.value,
            "sample": self.sample,
            "samples": self.samples,
            "under_warn": self.under,
        }


@dataclass(frozen=True)
class CollisionReport:
    """Every pair of measured gestures, closest first, and what could not be measured."""

    pairs: tuple[PairMargin, ...]
    samples: tuple[SampleMargin, ...]
    unmeasured: tuple[str, ...]  # gestures of the database with no sample measured
    warn: float = WARN
    measured_from: str = "samples"  # or "enrolled references", "references" (of the database)

    @property
    def flagged(self) -> tuple[PairMargin, ...]:
        """The pairs closer than ``warn``, closest first."""
        return tuple(p for p in self.pairs if p.closeness is not Closeness.CLEAR)

    def to_json(self) -> dict[str, Any]:
        return {
            "warn": self.warn,
            "measured_from": self.measured_from,
            "flagged": [p.to_json() for p in self.flagged],
            "pairs": [p.to_json() for p in self.pairs],
            "samples": [
                {
                    "source": s.source,
                    "gesture": s.gesture,
                    "own": _num(s.own),
                    "rival": s.rival,
                    "rival_distance": _num(s.rival_distance),
                    "margin": _num(s.margin),
                    "distances": {h: _num(d) for h, d in s.distances},
                }
                for s in self.samples
            ],
            "unmeasured": list(self.unmeasured),
        }


def _num(v: float) -> float | str:
    if math.isfinite(v):
        return float(f"{v:.6g}")
    return "inf" if v > 0 else "-inf"


def _ratio(rival: float, own: float) -> float:
    if own <= 0:
        return math.inf
    return rival / own


def enrolled_source(reference: Reference) -> str | None:
    """The sample an enrolled reference was made from (``<gesture>/<file>``), else None."""
    if not reference.source.startswith(_ENROLLED):
        return None
    _diver, _sep, rest = reference.source[len(_ENROLLED) :].partition("/")
    return rest or None


def _without(db: GestureDatabase, keep: Sequence[Reference]) -> Recognizer:
    return Recognizer(replace(db, references=tuple(keep)), threshold=math.inf, max_ratio=math.inf)


def _distances(
    db: GestureDatabase, sample: Observation | Prepared, source: str, cache: dict[str, Recognizer]
) -> dict[str, float]:
    """The sample's error per gesture, the references made from ``source`` left out."""
    own = [r for r in db.references if enrolled_source(r) == source or r.source == source]
    key = source if own else ""
    rec = cache.get(key)
    if rec is None:
        rec = _without(db, [r for r in db.references if r not in own]) if own else _without(db, db.references)
        cache[key] = rec
    got = rec.recognize_prepared(sample) if isinstance(sample, Prepared) else rec.recognize(sample)
    return {g: float(got.scores.get(g, math.inf)) for g in db.gestures}


def _as_prepared(ref: Reference) -> Prepared:
    """A reference as a pre-processed window, to be matched like a drawing."""
    pts = np.asarray(ref.points, dtype=float)
    return Prepared(pts, pts[:, 2].copy(), 0.0, (1.0, 1.0), 1.0, 0, 1, raw_count=len(pts), window=(0, len(pts) - 1))


def measure_samples(
    db: GestureDatabase, samples: Sequence[tuple[str, str, Observation | Prepared]]
) -> tuple[SampleMargin, ...]:
    """Each ``(gesture, source, observation)`` sample measured against ``db``, leave one out;
    samples of gestures outside ``db`` raise InputError, samples no reference of their own
    gesture is left for are skipped."""
    unknown = sorted({g for g, _s, _o in samples} - set(db.gestures))
    if unknown:
        raise InputError(f"gestures {unknown} are not in the database (it knows {', '.join(db.gestures)})")
    cache: dict[str, Recognizer] = {}
    out: list[SampleMargin] = []
    for g, source, obs in samples:
        d = _distances(db, obs, source, cache)
        if len(d) < 2 or not math.isfinite(d[g]):
            continue
        out.append(SampleMargin(source, g, tuple(d.items())))
    return tuple(out)


def check_collisions(
    db: GestureDatabase,
    samples: Sequence[tuple[str, str, Observation]] | None = None,
    *,
    warn: float = WARN,
) -> CollisionReport:
    """The pairs of ``db``'s gestures that the diver's ``samples`` (``(gesture, source,
    observation)``, non-gestures ``_...`` ignored) put close together (module docstring).
    Without samples, the database's enrolled references, else all its references."""
    if len(db.gestures) < 2:
        raise InputError(f"the database knows {len(db.gestures)} gesture; nothing to tell apart")
    what = "samples"
    if samples is None:
        refs = [r for r in db.references if enrolled_source(r)]
        what = "enrolled references" if refs else "references"
        measured = measure_samples(db, [(r.gesture, r.source, _as_prepared(r)) for r in refs or db.references])
    else:
        gestures = [s for s in samples if not s[0].startswith("_")]
        if not gestures:
            raise InputError("no gesture samples to check (only non-gestures)")
        measured = measure_samples(db, gestures)
    pairs = _pairs(db, measured, warn)
    seen = {s.gesture for s in measured}
    return CollisionReport(pairs, measured, tuple(g for g in db.gestures if g not in seen), warn, what)


def _pairs(db: GestureDatabase, measured: Sequence[SampleMargin], warn: float) -> tuple[PairMargin, ...]:
    """Every pair with a measured sample on either side, by margin, closest first. A sample's
    margin to each other gesture (not only its nearest) counts for that pair."""
    per: dict[tuple[str, str], list[tuple[float, str, str]]] = {}
    for s in measured:
        for h in db.gestures:
            if h != s.gesture:
                key = (s.gesture, h) if s.gesture < h else (h, s.gesture)
                per.setdefault(key, []).append((s.margin_to(h), s.gesture, s.source))
    out = []
    for (a, b), got in per.items():
        m, first, sample = min(got)
        closeness = Closeness.COLLIDES if m <= 1.0 else Closeness.CLOSE if m < warn else Closeness.CLEAR
        second = b if first == a else a
        out.append(PairMargin(first, second, m, sample, len(got), sum(v < warn for v, _g, _s in got), closeness))
    return tuple(sorted(out, key=lambda p: (p.margin, p.first, p.second)))


#: What tells each gesture apart when it comes too close to another (the shapes of issue 4).
_HINTS = {
    "triangle": "draw three straight sides and close it at the start",
    "square": "draw four square corners and close it at the start",
    "hourglass": "cross the diagonals clearly and close it at the start",
    "half_arrow": "draw the barb sharper and shorter than the shaft",
    "two": "draw the middle bar and the bottom bar the full width",
    "five": "draw the top bar first and the middle bar the full width",
}


def _name(g: str) -> str:
    return g.replace("_", " ")


def render_collisions(report: CollisionReport, *, limit: int = 5) -> str:
    """The report for the diver, from the typed results: the flagged pairs (at most ``limit``),
    closest first, each with its margin and what to do, else the closest pair."""
    what = {"samples": "your samples", "enrolled references": "your enrolled references"}.get(
        report.measured_from, "the database's references"
    )
    yours = "your " if report.measured_from != "references" else "the "
    lines = []
    if not report.pairs:
        lines.append(f"no pair of gestures could be measured from {what}")
    elif not report.flagged:
        p = report.pairs[0]
        lines.append(
            f"no gestures collide: {what} keep every pair at least {report.warn:g}x apart "
            f"(closest: {yours}{_name(p.first)} and {yours}{_name(p.second)}, {p.margin:.2f}x)"
        )
    for p in report.flagged[:limit]:
        hint = _HINTS.get(p.first, f"draw {yours}{_name(p.first)} more distinctly")
        head = "collide" if p.closeness is Closeness.COLLIDES else "are close"
        lines.append(
            f"{yours}{_name(p.first)} and {yours}{_name(p.second)} {head}: {p.margin:.2f}x apart "
            f"({p.sample}; {p.under} of {p.samples} samples under {report.warn:g}x); {hint}, or re-enrol"
        )
    if len(report.flagged) > limit:
        lines.append(f"... and {len(report.flagged) - limit} more close pairs (--json lists them all)")
    if report.unmeasured:
        lines.append(f"not measured (no sample): {', '.join(report.unmeasured)}")
    if report.measured_from != "samples":
        lines.append(
            "(measured on the windows the references keep, without lead-ins or the parts of a drawing "
            "another gesture may match: give the folder of samples for the full check)"
        )
    return "\n".join(lines)
