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
is the part of its name before the last ``-`` (:func:`family_of`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from robochat.gestures.observation import Observation, Sample, write_csv
from robochat.gestures.shapes import GESTURE_PATHS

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


@dataclass(frozen=True)
class Traits:
    """One diver of a family. Lengths in unit-box units unless named ``_px``."""

    fps: float = 30.0
    speed: float = 1.3  # unit-box lengths per second at the peak of a stroke
    speed_cv: float = 0.15  # per-stroke variation of the speed
    lognormal_sigma: float = 0.3  # the skew of a stroke's speed bell
    pause_prob: float = 0.8
    pause_s: float = 0.25
    hesitate_prob: float = 0.0  # a stop in the middle of a stroke
    vertex_bias: float = 0.02  # fixed misplacement of each vertex, per gesture
    vertex_jitter: float = 0.02  # per sample
    wobble: float = 0.01  # low-frequency sideways wobble (unit box)
    rounding: float = 0.0  # share of the adjacent strokes a corner is cut by
    overshoot: float = 0.0  # the card runs past a corner and comes back
    aspect: float = 1.0
    slant: float = 0.0
    tremor_px: float = 1.0
    dropout: float = 0.02  # chance a frame starts a burst of lost detections
    burst: float = 2.0  # mean burst length (frames)
    lead_prob: float = 0.5  # chance of a lead-in (and, independently, a lead-out)
    lead_len: float = 0.6  # lead length, in gesture sizes
    reverse_prob: float = 0.3
    size_px: float = 190.0
    card_px: float = 55.0
    drift_px: float = 6.0


def _u(rng: np.random.Generator, a: float, b: float) -> float:
    return float(rng.uniform(a, b))


def _base(rng: np.random.Generator) -> Traits:
    return Traits(
        fps=float(rng.choice([25.0, 30.0])),
        speed=_u(rng, 0.9, 1.8),
        speed_cv=_u(rng, 0.05, 0.2),
        lognormal_sigma=_u(rng, 0.2, 0.4),
        pause_prob=_u(rng, 0.6, 1.0),
        pause_s=_u(rng, 0.15, 0.4),
        vertex_bias=_u(rng, 0.0, 0.03),
        vertex_jitter=_u(rng, 0.01, 0.03),
        wobble=_u(rng, 0.0, 0.015),
        aspect=math.exp(rng.normal(0, 0.05)),
        slant=float(rng.normal(0, 0.04)),
        tremor_px=_u(rng, 0.4, 1.8),
        dropout=_u(rng, 0.0, 0.04),
        lead_prob=_u(rng, 0.3, 0.8),
        lead_len=_u(rng, 0.3, 0.8),
        reverse_prob=_u(rng, 0.0, 0.4),
        size_px=_u(rng, 150, 240),
        card_px=_u(rng, 40, 75),
        drift_px=_u(rng, 1, 12),
    )


def family_traits(name: str, rng: np.random.Generator) -> Traits:
    """A random diver of family ``name`` (one of :data:`FAMILIES`)."""
    if name not in FAMILIES:
        raise ValueError(f"unknown family {name!r}; expected one of {', '.join(FAMILIES)}")
    return _family(name, rng)


def _family(name: str, rng: np.random.Generator) -> Traits:
    t = _base(rng)
    u = lambda a, b: _u(rng, a, b)  # noqa: E731 - short local alias
    changes: dict[str, dict[str, float]] = {
        "rhythm": {"speed": u(0.6, 2.6), "speed_cv": u(0.3, 0.5), "lognormal_sigma": u(0.4, 0.6)},
        "pauses": {"pause_prob": u(0.9, 1.0), "pause_s": u(0.5, 1.0), "hesitate_prob": u(0.2, 0.5)},
        "rushed": {"pause_prob": u(0.0, 0.3), "pause_s": u(0.05, 0.15), "speed": u(1.8, 2.8)},
        "vertex": {"vertex_bias": u(0.05, 0.09), "overshoot": u(0.04, 0.1)},
        "sloppy": {"wobble": u(0.03, 0.05), "vertex_jitter": u(0.04, 0.06), "tremor_px": u(2.0, 3.5)},
        "rounded": {"rounding": u(0.15, 0.3), "pause_prob": u(0.0, 0.4)},
        "stretched": {"aspect": math.exp(rng.choice([-1, 1]) * u(0.15, 0.3))},
        "slanted": {"slant": float(rng.choice([-1, 1])) * u(0.15, 0.3)},
        "lowfps": {"fps": float(rng.choice([10.0, 12.0, 15.0])), "dropout": u(0.04, 0.1), "burst": u(2, 4)},
        "leads": {"lead_prob": 1.0, "lead_len": u(0.8, 1.4)},
        "backwards": {"reverse_prob": u(0.5, 0.9)},
    }
    return replace(t, **changes[name])


FAMILIES: tuple[str, ...] = (
    "rhythm",
    "pauses",
    "rushed",
    "vertex",
    "sloppy",
    "rounded",
    "stretched",
    "slanted",
    "lowfps",
    "leads",
    "backwards",
)
# Fixed before any measurement: families that only ever test (never train or calibrate).
TEST_FAMILIES: tuple[str, ...] = ("rushed", "slanted", "lowfps")
TRAIN_FAMILIES: tuple[str, ...] = tuple(f for f in FAMILIES if f not in TEST_FAMILIES)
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
