"""Families of simulated divers, independent of :mod:`robochat.gestures.sim.simulate`.

A database trained on one simulator learns that simulator's habits. To train and calibrate
for divers nobody trained on, this module draws the six gestures with a different motion
model and in *families*: each family exaggerates one way a diver departs from the vertex
path (rhythm, pauses, vertex bias, sloppiness, corner rounding, aspect, slant, frame rate,
drop-outs, lead-in and lead-out, drawing direction), the other traits staying moderate.
Holding a whole family out of training is then a test on a kind of diver the database has
never met.

The motion model: a stroke's speed follows a log-normal bell (the sigma-lognormal model of
handwriting, Plamondon), not the minimum-jerk profile of ``simulate``; corners may be cut by
a quadratic curve; sloppiness is a low-frequency sideways wobble; a diver has a fixed,
per-gesture bias of each vertex (always drawing a two's top bar short), on top of the
per-sample jitter. Frames are lost in bursts. Everything is deterministic for a seed.

Dataset layout as everywhere: ``<root>/<family>-<NN>/<gesture>/<NN>.csv`` and
``<root>/<family>-<NN>/_noise/<NN>.csv`` (:func:`generate_families`); the family of a user
is the part of its name before the last ``-`` (:func:`family_of`). The families themselves
(:class:`Traits`, :data:`FAMILIES`) are defined in :mod:`robochat.gestures.sim.family_traits`
and exported here too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from robochat.gestures.observation import Observation, Sample, write_csv
from robochat.gestures.shapes import GESTURE_PATHS
from robochat.gestures.sim.family_traits import (
    FAMILIES,
    TEST_FAMILIES,
    TRAIN_FAMILIES,
    Traits,
    _family,
    _u,
    family_traits,
)

__all__ = [
    "FAMILIES",
    "FAMILY_NOISE",
    "TEST_FAMILIES",
    "TRAIN_FAMILIES",
    "Traits",
    "draw_family_gesture",
    "draw_family_noise",
    "family_biases",
    "family_of",
    "family_traits",
    "family_samples",
    "generate_families",
]

_NO_MIRROR = frozenset({"two", "five"})
_CLOSED = frozenset({"triangle", "square"})


# Non-gestures a diver may draw by accident or on purpose between cards.
FAMILY_NOISE: tuple[str, ...] = ("zigzag", "wave", "loop", "arc", "letter", "star", "scrawl", "circle")


def family_of(user: str) -> str:
    """The family of a dataset user named ``<family>-<NN>``."""
    return user.rsplit("-", 1)[0]


def _rot(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def _corners(v: np.ndarray, tr: Traits, rng: np.random.Generator) -> list[np.ndarray]:
    """Strokes (each (m, 2)) through vertices ``v`` (K, 2), one per vertex-to-vertex movement
    (the diver may pause between them), corners rounded or overshot."""
    strokes: list[np.ndarray] = []
    cur: list[np.ndarray] = [v[0]]
    for i in range(1, len(v) - 1):
        a, b, c = v[i - 1], v[i], v[i + 1]
        if tr.rounding > 0:
            r = tr.rounding * (0.6 + 0.8 * rng.random())
            p, q = b + (a - b) * r, b + (c - b) * r
            s = np.linspace(0.0, 1.0, 9)[:, None]
            cur.extend(list((1 - s) ** 2 * p + 2 * s * (1 - s) * b + s**2 * q))
        elif tr.overshoot > 0:
            d = (b - a) / max(float(np.hypot(*(b - a))), 1e-9)
            cur.extend([b + d * tr.overshoot * rng.random(), b])
        else:
            cur.append(b)
        strokes.append(np.array(cur))
        cur = [cur[-1]]
    cur.append(v[-1])
    strokes.append(np.array(cur))
    return [s for s in strokes if len(s) > 1]


def _timeline(
    strokes: Sequence[np.ndarray], tr: Traits, rng: np.random.Generator, scale: float, pauses: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 2) at the frame times (n,) of the strokes drawn in turn."""
    dt = 1.0 / tr.fps
    out_t: list[float] = []
    out_p: list[np.ndarray] = []
    t = 0.0

    def hold(p: np.ndarray, d: float) -> None:
        nonlocal t
        for _ in range(int(d / dt)):
            out_t.append(t)
            out_p.append(p)
            t += dt

    for k, s in enumerate(strokes):
        seg = np.hypot(*np.diff(s, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        length = float(cum[-1]) / scale
        speed = tr.speed * math.exp(rng.normal(0.0, tr.speed_cv))
        dur = max(0.12, 1.6 * length / speed)
        n = max(3, int(dur / dt))
        tau = (np.arange(n) + 1) / n
        # Log-normal speed bell: progress is its CDF, normalised to end at 1.
        z = (np.log(tau) - math.log(0.4)) / (2.0 * tr.lognormal_sigma)
        cdf = 0.5 * (1.0 + np.array([math.erf(v / math.sqrt(2.0)) for v in z]))
        prog = cdf / cdf[-1]
        if rng.random() < tr.hesitate_prob:
            m = int(rng.integers(n // 4, max(n // 4 + 1, 3 * n // 4)))
            stop = np.full(int(rng.uniform(0.15, 0.4) / dt), prog[m])
            prog = np.concatenate([prog[:m], stop, prog[m:]])
        d = np.clip(prog, 0, 1) * cum[-1]
        xy = np.column_stack([np.interp(d, cum, s[:, 0]), np.interp(d, cum, s[:, 1])])
        for p in xy:
            out_t.append(t)
            out_p.append(p)
            t += dt
        if pauses and k < len(strokes) - 1 and rng.random() < tr.pause_prob:
            hold(s[-1], tr.pause_s * math.exp(rng.normal(0, 0.3)))
    return np.array(out_t), np.array(out_p)


def _render(strokes: list[np.ndarray], tr: Traits, rng: np.random.Generator, *, pauses: bool) -> Observation:
    """Unit-box strokes (y up) -> an observation of the two cards in a 640x480 image."""
    allp = np.vstack(strokes)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    size = tr.size_px * math.exp(rng.normal(0, 0.12))
    size = min(size, 380.0 / max(float((hi - lo).max()), 1e-9))
    centre = np.array([_u(rng, 230, 410), _u(rng, 180, 300)])

    def px(p: np.ndarray) -> np.ndarray:
        q = (p - (lo + hi) / 2) * size
        return centre + q * np.array([1.0, -1.0])

    strokes = [px(s) for s in strokes]
    start, end = strokes[0][0], strokes[-1][-1]
    reach = float((hi - lo).max()) * size / 2
    ang = rng.uniform(0, 2 * math.pi)
    origin = centre + (reach + tr.card_px) * np.array([math.cos(ang), math.sin(ang)])
    lead = tr.lead_len * size
    if rng.random() < tr.lead_prob:  # lead-in: a curved approach from somewhere off the drawing
        a = rng.uniform(0, 2 * math.pi)
        src = start + lead * np.array([math.cos(a), math.sin(a)])
        mid = (src + start) / 2 + rng.normal(0, 0.15 * lead, 2)
        s = np.linspace(0, 1, 12)[:, None]
        strokes.insert(0, (1 - s) ** 2 * src + 2 * s * (1 - s) * mid + s**2 * start)
    if rng.random() < tr.lead_prob:
        a = rng.uniform(0, 2 * math.pi)
        dst = end + lead * np.array([math.cos(a), math.sin(a)])
        s = np.linspace(0, 1, 12)[:, None]
        strokes.append(end + s * (dst - end) + np.sin(np.pi * s) * rng.normal(0, 0.1 * lead, 2))
    t, free = _timeline(strokes, tr, rng, size, pauses)
    t0 = _u(rng, 0.1, 0.3)  # the card rests before and after
    pre, post = int(t0 * tr.fps), int(_u(rng, 0.1, 0.3) * tr.fps)
    free = np.vstack([np.repeat(free[:1], pre, 0), free, np.repeat(free[-1:], post, 0)])
    n = len(free)
    t = np.arange(n) / tr.fps
    # Wobble: a slow sideways wander; tremor: white-ish noise; drift: both cards move.
    wob = np.cumsum(rng.normal(0, 1, (n, 2)), axis=0)
    wob -= np.linspace(0, 1, n)[:, None] * wob[-1]
    wob *= tr.wobble * size / max(float(np.abs(wob).max()), 1e-9)
    drift = np.linspace(0, 1, n)[:, None] * rng.normal(0, tr.drift_px, 2)
    free = free + wob + drift + rng.normal(0, tr.tremor_px, (n, 2))
    org = origin + drift + rng.normal(0, 0.5, (n, 2))
    keep = np.ones(n, dtype=bool)
    k = 0
    while k < n:
        if rng.random() < tr.dropout:
            b = 1 + int(rng.poisson(max(tr.burst - 1, 0)))
            keep[k : k + b] = False
            k += b
        k += 1
    keep[[0, -1]] = True
    inside = (free[:, 0] >= 0) & (free[:, 0] < 640) & (free[:, 1] >= 0) & (free[:, 1] < 480)
    keep &= inside
    return Observation.from_tracks(
        {0: np.column_stack([t, org]), 1: np.column_stack([t[keep], free[keep]])},
        side={0: tr.card_px, 1: tr.card_px},
    )


def family_biases(tr: Traits, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {g: rng.normal(0, tr.vertex_bias, (len(p), 2)) for g, p in GESTURE_PATHS.items()}


def draw_family_gesture(
    gesture: str,
    tr: Traits,
    rng: np.random.Generator,
    bias: np.ndarray | None = None,
    *,
    handedness: str | None = None,
    rotation_deg: float | None = None,
) -> Observation:
    """One gesture by a diver with traits ``tr`` (``bias``: the diver's vertex bias for it).

    ``rotation_deg`` (counter-clockwise as displayed) fixes the orientation instead of a random
    one: the issue's path turned by it, after the mirror image of a right-handed half arrow
    (which then points the other way, as in :mod:`robochat.gestures.sim.simulate`)."""
    v = np.asarray(GESTURE_PATHS[gesture], dtype=float).copy()
    if bias is not None:
        v = v + bias
    if gesture in _CLOSED and rng.random() < 0.5:  # start at another vertex of the closed shape
        k = int(rng.integers(1, len(v) - 1))
        v = np.vstack([v[k:-1], v[: k + 1]])
    mirror = (handedness == "right") if gesture == "half_arrow" else (gesture not in _NO_MIRROR and rng.random() < 0.5)
    if mirror:
        v[:, 0] *= -1
    if rng.random() < tr.reverse_prob:
        v = v[::-1]
    v = v @ np.array([[tr.aspect, tr.slant], [0.0, 1.0 / tr.aspect]]).T
    v = v + rng.normal(0, tr.vertex_jitter, v.shape)
    turn = rng.uniform(0, 2 * math.pi)
    v = v @ _rot(turn if rotation_deg is None else math.radians(rotation_deg)).T
    return _render(_corners(v, tr, rng), tr, rng, pauses=True)


def _noise_path(kind: str, rng: np.random.Generator) -> tuple[list[np.ndarray], bool]:
    s = np.linspace(0, 1, 60)
    if kind == "zigzag":
        k = int(rng.integers(4, 8))
        x = np.linspace(0, 1, k + 1)
        y = np.where(np.arange(k + 1) % 2 == 0, 0.0, rng.uniform(0.2, 0.5))
        return [np.column_stack([x, y])], True
    if kind == "wave":
        return [np.column_stack([s, 0.2 * np.sin(2 * np.pi * rng.uniform(1.5, 3) * s)])], False
    if kind == "loop":  # a pigtail: a stroke with a loop in it
        a = np.linspace(0, 2 * np.pi, 60)
        return [np.column_stack([s * 1.5 + 0.25 * np.sin(a), 0.3 * (1 - np.cos(a))])], False
    if kind == "arc":
        a = np.linspace(0, rng.uniform(0.8, 1.3) * np.pi, 50)
        return [np.column_stack([np.cos(a), np.sin(a)])], False
    if kind == "letter":
        letters = {
            "L": [(0, 1), (0, 0), (0.6, 0)],
            "U": [(0, 1), (0, 0), (0.7, 0), (0.7, 1)],
            "N": [(0, 0), (0, 1), (0.7, 0), (0.7, 1)],
            "Z": [(0, 1), (0.7, 1), (0, 0), (0.7, 0)],
            "M": [(0, 0), (0, 1), (0.4, 0.4), (0.8, 1), (0.8, 0)],
            "W": [(0, 1), (0.2, 0), (0.4, 0.7), (0.6, 0), (0.8, 1)],
        }
        v = np.array(letters[str(rng.choice(sorted(letters)))], dtype=float)
        return [v], True
    if kind == "star":
        a = np.pi / 2 + np.arange(6) * 4 * np.pi / 5
        return [np.column_stack([np.cos(a), np.sin(a)])], True
    if kind == "circle":
        a = rng.uniform(0, 2 * np.pi) + np.linspace(0, 2 * np.pi * rng.uniform(0.95, 1.2), 70)
        return [np.column_stack([np.cos(a), rng.uniform(0.7, 1) * np.sin(a)])], False
    pts = np.cumsum(rng.normal(0, 1, (int(rng.integers(15, 25)), 2)), axis=0)  # scrawl
    return [pts], False


def draw_family_noise(kind: str, tr: Traits, rng: np.random.Generator) -> Observation:
    """A non-gesture of ``kind`` (one of :data:`FAMILY_NOISE`) by a diver with traits ``tr``."""
    (path,), corners = _noise_path(kind, rng)
    path = path @ _rot(rng.uniform(0, 2 * math.pi)).T
    path = path + rng.normal(0, tr.vertex_jitter, path.shape) * (1 if corners else 0.2)
    strokes = _corners(path, replace(tr, overshoot=0.0), rng) if corners else [path]
    return _render(strokes, tr, rng, pauses=corners)


def family_samples(
    families: Sequence[str] = FAMILIES, *, divers: int = 2, per_gesture: int = 6, noise: int = 8, seed: int = 0
) -> list[Sample]:
    """Samples (in memory; ``path`` is the relative file name) of ``divers`` divers per family."""
    out: list[Sample] = []
    for fam in families:
        if fam not in FAMILIES:
            raise ValueError(f"unknown family {fam!r}; expected one of {', '.join(FAMILIES)}")
        for d in range(divers):
            rng = np.random.default_rng([seed, FAMILIES.index(fam), d])
            tr = _family(fam, rng)
            bias = family_biases(tr, rng)
            user = f"{fam}-{d + 1:02d}"
            for g in GESTURE_PATHS:
                for n in range(per_gesture):
                    hand = ("left" if n % 2 == 0 else "right") if g == "half_arrow" else None
                    obs = draw_family_gesture(g, tr, rng, bias[g], handedness=hand)
                    out.append(Sample(user, g, Path(user, g, f"{n + 1:02d}.csv"), obs))
            for n in range(noise):
                obs = draw_family_noise(FAMILY_NOISE[n % len(FAMILY_NOISE)], tr, rng)
                out.append(Sample(user, "_noise", Path(user, "_noise", f"{n + 1:02d}.csv"), obs))
    return out


def generate_families(root: str | Path, families: Sequence[str] = FAMILIES, **kwargs: int) -> list[Path]:
    """Write :func:`family_samples` as a dataset folder; returns the files written."""
    r = Path(root)
    files = []
    for s in family_samples(families, **kwargs):
        write_csv(s.observation, r / s.path)
        files.append(r / s.path)
    return files
