"""Simulated divers: realistic observations of the six gestures and of non-gestures.

A diver holds the *origin* card nearly still and draws with the *free* card around it, in
front of a camera (default 640x480 px at 30 fps, cards 40-80 px wide). Each
:class:`SimulatedDiver` has their own traits: rhythm (speed and its variation), pauses at
the vertices (the paper asks divers to pause there, section III), tremor, motion-blur
drop-outs while the card moves fast, lead-in and lead-out movements (often entering from
the frame edge), camera and diver drift that moves both cards, and shape distortion.
Every sample gets a random rotation (any orientation), size, direction and, where the
gesture allows, a mirror image.

Handedness convention (``half_arrow``): the path of issue 4, ``(0,0) -> (1,0) ->
(0.72,0.28)`` in the y-up frame, is **left**-handed: looking along the shaft towards the
tip, the barb lies on the left, as the image is displayed (image y points down, so the
shape is drawn with y flipped and looks the way the issue writes it). Its mirror image is
**right**-handed. Rotations and reversing the drawing direction keep the handedness; only
a mirror image changes it. ``two`` and ``five`` are mirror images of each other, so they
are never mirrored (reversing them equals a 180 degree rotation, which is allowed).
``triangle``, ``square`` and ``hourglass`` may be mirrored freely.

Ground truth of each sample (handedness, rotation, size, duration ...) is in
:class:`Drawing`; :func:`generate_dataset` also writes it to ``<root>/manifest.csv``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robochat.gestures.observation import Observation, write_csv

__all__ = [
    "FRAME",
    "GESTURE_PATHS",
    "MANIFEST_FIELDS",
    "NOISE_KINDS",
    "Drawing",
    "SimulatedDiver",
    "draw",
    "draw_noise",
    "generate_dataset",
    "read_manifest",
    "simulate",
    "simulate_noise",
]

FRAME: tuple[int, int] = (640, 480)

# Vertex paths of issue 4 (x right, y up, unit box).
GESTURE_PATHS: dict[str, tuple[tuple[float, float], ...]] = {
    "triangle": ((0, 0), (1, 0), (0.5, 0.87), (0, 0)),
    "square": ((0, 1), (1, 1), (1, 0), (0, 0), (0, 1)),
    "hourglass": ((0, 1), (1, 1), (0, 0), (1, 0), (0, 1)),
    "half_arrow": ((0, 0), (1, 0), (0.72, 0.28)),
    "two": ((0, 1), (0.7, 1), (0.7, 0.5), (0, 0.5), (0, 0), (0.7, 0)),
    "five": ((0.7, 1), (0, 1), (0, 0.5), (0.7, 0.5), (0.7, 0), (0, 0)),
}
# Mirroring would turn these into another gesture (two <-> five).
_NO_MIRROR = frozenset({"two", "five"})
NOISE_KINDS: tuple[str, ...] = ("scribble", "near_line", "circle", "spiral", "wander")

MANIFEST_FIELDS: tuple[str, ...] = (
    "path", "user", "gesture", "kind", "handedness", "mirrored", "reversed",
    "rotation_deg", "orientation_deg", "size_px", "duration_s", "card_side_px", "fps",
)


@dataclass(frozen=True)
class SimulatedDiver:
    """The traits of one simulated diver (all drawn once per diver by :meth:`random`).

    Speeds are in gesture sizes per second (the unit box), times in seconds, lengths in
    pixels unless named otherwise.
    """

    name: str = "diver"
    speed: float = 1.2  # unit-box lengths per second while moving
    speed_jitter: float = 0.2  # log-normal sigma of the per-segment speed
    pause_mean: float = 0.3  # mean pause at a vertex (s)
    pause_prob: float = 0.9  # chance of pausing at a vertex
    tremor_px: float = 1.5  # std of the hand tremor (AR(1), a few Hz)
    detect_px: float = 0.6  # std of the marker detector's white noise
    bow: float = 0.04  # std of the sideways bow of a straight segment (fraction of its length)
    vertex_jitter: float = 0.03  # std of the vertex misplacement (unit box)
    aspect: float = 1.0  # the diver's habitual stretch of x against y
    shear: float = 0.0  # and habitual slant
    size_px: float = 200.0  # typical gesture size (largest extent)
    card_side_px: float = 60.0  # apparent side of the cards
    blur: float = 0.5  # motion-blur drop-out strength
    lead_in_prob: float = 0.7
    lead_out_prob: float = 0.7
    edge_entry_prob: float = 0.5  # lead-in from (lead-out to) the frame edge
    drift_px: float = 10.0  # camera/diver drift moving both cards over a gesture
    drift_deg: float = 1.0  # camera roll drift
    origin_jitter_px: float = 1.0  # the held origin card's own shake
    origin_drift_px: float = 4.0  # and slow drift
    reverse_prob: float = 0.3  # chance of drawing a gesture backwards

    @classmethod
    def random(cls, rng: np.random.Generator, name: str = "diver") -> SimulatedDiver:
        """A diver with plausible random traits."""
        u = rng.uniform
        return cls(
            name=name,
            speed=float(u(0.7, 2.2)),
            speed_jitter=float(u(0.1, 0.3)),
            pause_mean=float(u(0.12, 0.5)),
            pause_prob=float(u(0.6, 1.0)),
            tremor_px=float(u(0.5, 2.5)),
            detect_px=float(u(0.3, 1.0)),
            bow=float(u(0.0, 0.06)),
            vertex_jitter=float(u(0.015, 0.045)),
            aspect=float(math.exp(rng.normal(0.0, 0.08))),
            shear=float(rng.normal(0.0, 0.06)),
            size_px=float(u(140.0, 260.0)),
            card_side_px=float(u(40.0, 80.0)),
            blur=float(u(0.2, 0.8)),
            lead_in_prob=float(u(0.4, 1.0)),
            lead_out_prob=float(u(0.4, 1.0)),
            edge_entry_prob=float(u(0.2, 0.8)),
            drift_px=float(u(2.0, 25.0)),
            drift_deg=float(u(0.0, 2.0)),
            origin_jitter_px=float(u(0.4, 1.6)),
            origin_drift_px=float(u(1.0, 8.0)),
            reverse_prob=float(u(0.0, 0.5)),
        )


@dataclass(frozen=True, eq=False)
class Drawing:
    """One simulated sample and its ground truth.

    ``vertices_px`` has shape (K, 2): the intended (clean, drift-free) vertices in image
    pixels, in drawing order. ``rotation_deg`` is counter-clockwise as displayed (y up),
    applied to the issue's vertex path after the optional mirror (x -> -x) and reversal.
    ``duration_s`` is the gesture proper, without lead-in and lead-out.
    """

    observation: Observation
    gesture: str
    kind: str = ""  # the non-gesture kind (scribble, circle ...) for noise, else ""
    handedness: str | None = None  # "left"/"right" for half_arrow, else None
    mirrored: bool = False
    reversed: bool = False
    rotation_deg: float = 0.0
    size_px: float = 0.0
    centre: tuple[float, float] = (0.0, 0.0)
    duration_s: float = 0.0
    card_side_px: float = 0.0
    fps: float = 30.0
    origin_marker: int = 0
    free_marker: int = 1
    vertices_px: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    start_s: float = 0.0  # time the gesture proper starts (after the lead-in)

    @property
    def orientation_deg(self) -> float:
        """Direction of the issue path's x axis as displayed (counter-clockwise, y up), in [0, 360).

        For half_arrow, the way the shaft points. The mirror (x -> -x) comes before the
        rotation, so a mirrored drawing points the other way: rotation + 180.
        """
        return (self.rotation_deg + (180.0 if self.mirrored else 0.0)) % 360.0

    @property
    def free_track(self) -> np.ndarray:
        """Shape (M, 3): t, x, y of the drawing card, in image pixels."""
        return self.observation.track(self.free_marker)

    @property
    def origin_track(self) -> np.ndarray:
        """Shape (M, 3): t, x, y of the origin card, in image pixels."""
        return self.observation.track(self.origin_marker)


# --- trajectory building blocks -------------------------------------------------------


def _min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress (Flash & Hogan 1985): human point-to-point reaching profile."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _along(poly: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc-length fractions ``s`` (shape (n,)) along ``poly`` (shape (m, 2))."""
    seg = np.hypot(*np.diff(poly, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= 0:
        return np.repeat(poly[:1], len(s), axis=0)
    d = s * cum[-1]
    return np.column_stack([np.interp(d, cum, poly[:, 0]), np.interp(d, cum, poly[:, 1])])


def _bowed(a: np.ndarray, b: np.ndarray, bow: float, n: int = 24) -> np.ndarray:
    """A straight stroke a -> b with a sideways bow (fraction of its length); shape (n, 2)."""
    s = np.linspace(0.0, 1.0, n)
    d = b - a
    normal = np.array([-d[1], d[0]])
    return a + s[:, None] * d + (bow * np.sin(np.pi * s))[:, None] * normal


@dataclass
class _Timeline:
    """Pieces of a trajectory; each piece maps time to a position."""

    pieces: list[tuple[float, float, np.ndarray, bool]] = field(default_factory=list)
    t: float = 0.0

    def move(self, poly: np.ndarray, duration: float) -> None:
        self.pieces.append((self.t, self.t + duration, poly, True))
        self.t += duration

    def hold(self, point: np.ndarray, duration: float) -> None:
        if duration > 0:
            self.pieces.append((self.t, self.t + duration, point[None, :], False))
            self.t += duration

    def sample(self, times: np.ndarray) -> np.ndarray:
        """Positions at ``times`` (shape (n,)) -> shape (n, 2); clamped at both ends."""
        out = np.empty((len(times), 2))
        first = self.pieces[0][2][0]
        last = self.pieces[-1][2][-1]
        out[:] = first
        out[times >= self.t] = last
        for t0, t1, poly, moving in self.pieces:
            sel = (times >= t0) & (times < t1)
            if not sel.any():
                continue
            if moving:
                out[sel] = _along(poly, _min_jerk((times[sel] - t0) / max(t1 - t0, 1e-9)))
            else:
                out[sel] = poly[0]
        return out


def _ar1(rng: np.random.Generator, n: int, sigma: float, fps: float, hz: float = 4.0) -> np.ndarray:
    """Band-limited tremor: AR(1) noise, shape (n, 2), stationary std ``sigma``."""
    if n == 0 or sigma <= 0:
        return np.zeros((n, 2))
    a = math.exp(-2.0 * math.pi * hz / fps)
    e = rng.normal(0.0, sigma * math.sqrt(1.0 - a * a), (n, 2))
    out = np.empty((n, 2))
    out[0] = rng.normal(0.0, sigma, 2)
    for k in range(1, n):
        out[k] = a * out[k - 1] + e[k]
    return out


def _slow_walk(rng: np.random.Generator, n: int, amplitude: float) -> np.ndarray:
    """A smooth drift, shape (n, 2), starting at 0 and reaching about ``amplitude``."""
    if n == 0 or amplitude <= 0:
        return np.zeros((n, 2))
    knots = max(2, n // 20 + 2)
    pts = np.cumsum(rng.normal(0.0, 1.0, (knots, 2)), axis=0)
    pts -= pts[0]
    scale = np.abs(pts).max() or 1.0
    pts *= amplitude / scale
    x = np.linspace(0.0, knots - 1, n)
    k = np.arange(knots)
    return np.column_stack([np.interp(x, k, pts[:, 0]), np.interp(x, k, pts[:, 1])])


def _edge_point(rng: np.random.Generator, frame: tuple[int, int], near: np.ndarray) -> np.ndarray:
    """A point just outside the frame edge nearest to ``near`` (shape (2,))."""
    w, h = frame
    dists = [near[0], w - near[0], near[1], h - near[1]]
    side = int(np.argmin(np.asarray(dists) + rng.uniform(0, 120, 4)))
    out = 30.0
    if side == 0:
        return np.array([-out, near[1] + rng.normal(0, 60)])
    if side == 1:
        return np.array([w + out, near[1] + rng.normal(0, 60)])
    if side == 2:
        return np.array([near[0] + rng.normal(0, 60), -out])
    return np.array([near[0] + rng.normal(0, 60), h + out])


def _place(
    rng: np.random.Generator,
    shape: np.ndarray,
    size_px: float,
    card: float,
    frame: tuple[int, int],
    centre: tuple[float, float] | None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Put a shape (unit-box units, y up, shape (K, 2)) into the image.

    One unit becomes ``size_px`` pixels (shrunk when the shape would not fit the frame);
    the shape's bounding box is centred on ``centre`` (random when None) and y flipped.
    Returns (pixels (K, 2), origin card position (2,), the size used).
    """
    w, h = frame
    lo, hi = shape.min(axis=0), shape.max(axis=0)
    local = shape - (lo + hi) / 2.0
    local[:, 1] *= -1.0
    half = np.maximum(np.abs(local).max(axis=0), 1e-9)
    margin = card * 0.8
    size_px = float(min(size_px, (w - 2 * margin) / (2 * half[0]), (h - 2 * margin) / (2 * half[1])))
    pix_half = half * size_px
    if centre is None:
        cx = rng.uniform(margin + pix_half[0], max(margin + pix_half[0], w - margin - pix_half[0]))
        cy = rng.uniform(margin + pix_half[1], max(margin + pix_half[1], h - margin - pix_half[1]))
    else:
        cx, cy = centre
    c = np.array([cx, cy])
    pixels = c + local * size_px
    # The origin card sits beside the drawing; try a few spots that are inside the frame.
    reach = float(pix_half.max())
    for _ in range(20):
        ang = rng.uniform(0.0, 2.0 * math.pi)
        cand = c + (reach + card * rng.uniform(0.4, 1.2)) * np.array([math.cos(ang), math.sin(ang)])
        if card / 2 <= cand[0] <= w - card / 2 and card / 2 <= cand[1] <= h - card / 2:
            return pixels, cand, size_px
    return pixels, c + rng.normal(0.0, 0.1 * reach, 2), size_px


def _bbox_centre(points: np.ndarray) -> tuple[float, float]:
    c = (points.min(axis=0) + points.max(axis=0)) / 2.0
    return float(c[0]), float(c[1])


def _rotate(points: np.ndarray, deg: float) -> np.ndarray:
    a = math.radians(deg)
    r = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return points @ r.T


# --- the simulation ---------------------------------------------------------------------


def _render(
    rng: np.random.Generator,
    diver: SimulatedDiver,
    strokes: list[np.ndarray],
    *,
    corners: bool,
    clean: bool,
    fps: float,
    frame: tuple[int, int],
    origin: np.ndarray,
    t0: float,
    lead_in: bool,
    lead_out: bool,
    origin_marker: int,
    free_marker: int,
    seg_speed_px: float,
) -> tuple[Observation, float, float]:
    """Turn strokes (dense pixel polylines) into an observation; returns (obs, start, duration)."""
    tl = _Timeline()
    start_pt = strokes[0][0]
    end_pt = strokes[-1][-1]

    def pause() -> float:
        if clean:
            return 0.2
        if not corners or rng.random() > diver.pause_prob:
            return 0.0
        return float(diver.pause_mean * math.exp(rng.normal(0.0, 0.4)))

    if lead_in:
        src = (
            _edge_point(rng, frame, start_pt)
            if rng.random() < diver.edge_entry_prob
            else origin + rng.normal(0.0, diver.card_side_px, 2)
        )
        tl.move(_bowed(src, start_pt, float(rng.normal(0.0, 0.1))), float(rng.uniform(0.25, 0.7)))
    tl.hold(start_pt, pause() + (0.0 if clean else float(rng.uniform(0.05, 0.3))))
    start = tl.t
    for i, poly in enumerate(strokes):
        length = float(np.hypot(*np.diff(poly, axis=0).T).sum())
        jitter = 1.0 if clean else math.exp(rng.normal(0.0, diver.speed_jitter))
        tl.move(poly, max(0.15, length / (seg_speed_px * jitter)))
        if i < len(strokes) - 1:
            tl.hold(poly[-1], pause())
    duration = tl.t - start
    tl.hold(end_pt, pause() + (0.0 if clean else float(rng.uniform(0.05, 0.3))))
    if lead_out:
        dst = (
            _edge_point(rng, frame, end_pt)
            if rng.random() < diver.edge_entry_prob
            else end_pt + rng.normal(0.0, 1.5 * diver.card_side_px, 2)
        )
        tl.move(_bowed(end_pt, dst, float(rng.normal(0.0, 0.1))), float(rng.uniform(0.25, 0.7)))

    n = int(math.floor(tl.t * fps)) + 1
    times = np.arange(n) / fps
    free = tl.sample(times)
    org = np.repeat(origin[None, :], n, axis=0)
    keep_free = np.ones(n, dtype=bool)
    keep_org = np.ones(n, dtype=bool)
    if not clean:
        free = free + _ar1(rng, n, diver.tremor_px, fps) + rng.normal(0.0, diver.detect_px, (n, 2))
        org = (
            org
            + _slow_walk(rng, n, diver.origin_drift_px)
            + _ar1(rng, n, diver.origin_jitter_px, fps, hz=2.0)
            + rng.normal(0.0, diver.detect_px, (n, 2))
        )
        # Camera / diver drift moves both cards: a common translation plus a small roll
        # and zoom about the image centre.
        shift = _slow_walk(rng, n, diver.drift_px)
        roll = np.radians(_slow_walk(rng, n, diver.drift_deg)[:, 0])
        zoom = 1.0 + _slow_walk(rng, n, 0.03)[:, 0]
        c = np.array(frame, dtype=float) / 2.0

        def camera(p: np.ndarray) -> np.ndarray:
            q = p - c
            cs, sn = np.cos(roll), np.sin(roll)
            q = np.column_stack([cs * q[:, 0] - sn * q[:, 1], sn * q[:, 0] + cs * q[:, 1]])
            return c + zoom[:, None] * q + shift

        free, org = camera(free), camera(org)
        # Motion blur: the detector loses a fast card; occasional short occlusions too.
        v = np.concatenate([[0.0], np.hypot(*np.diff(free, axis=0).T)])
        p_drop = np.clip(diver.blur * (v - 6.0) / 10.0, 0.0, 0.85)
        keep_free &= rng.random(n) >= p_drop
        for _ in range(rng.poisson(0.3)):
            k = int(rng.integers(0, n))
            keep_free[k : k + int(rng.integers(2, 5))] = False
        keep_org &= rng.random(n) >= 0.02
    w, h = frame
    keep_free &= (free[:, 0] >= 0) & (free[:, 0] < w) & (free[:, 1] >= 0) & (free[:, 1] < h)
    keep_org &= (org[:, 0] >= 0) & (org[:, 0] < w) & (org[:, 1] >= 0) & (org[:, 1] < h)
    tt = times + t0
    obs = Observation.from_tracks(
        {
            origin_marker: np.column_stack([tt[keep_org], org[keep_org]]),
            free_marker: np.column_stack([tt[keep_free], free[keep_free]]),
        },
        side={origin_marker: diver.card_side_px, free_marker: diver.card_side_px},
    )
    return obs, start + t0, duration


def simulate(
    gesture: str,
    rng: np.random.Generator,
    diver: SimulatedDiver | None = None,
    *,
    origin_marker: int = 0,
    free_marker: int = 1,
    fps: float = 30.0,
    frame: tuple[int, int] = FRAME,
    centre: tuple[float, float] | None = None,
    size_px: float | None = None,
    rotation_deg: float | None = None,
    handedness: str | None = None,
    reverse: bool | None = None,
    mirror: bool | None = None,
    lead_in: bool | None = None,
    lead_out: bool | None = None,
    clean: bool = False,
    t0: float = 0.0,
) -> Drawing:
    """One sample of ``gesture`` by ``diver`` (a random diver when None), with ground truth.

    Unset options are drawn at random: rotation uniform in [0, 360), direction by the
    diver's ``reverse_prob``, mirror image 50 % (never for two/five; for half_arrow the
    mirror is set by ``handedness``, "left" or "right", random when None), size around
    the diver's ``size_px``. ``clean=True`` removes every imperfection (tremor, drift,
    drop-outs, lead-in/out, distortion, speed jitter) and pauses 0.2 s at each vertex, so
    the free card passes exactly through the vertices.
    """
    if gesture not in GESTURE_PATHS:
        raise ValueError(f"unknown gesture {gesture!r}; expected one of {', '.join(GESTURE_PATHS)}")
    if diver is None:
        diver = SimulatedDiver.random(rng)
    shape = np.asarray(GESTURE_PATHS[gesture], dtype=float)
    if gesture == "half_arrow":
        if handedness is None:
            handedness = "left" if rng.random() < 0.5 else "right"
        if handedness not in ("left", "right"):
            raise ValueError(f"handedness {handedness!r}; expected 'left' or 'right'")
        mirror = handedness == "right"
    elif gesture in _NO_MIRROR:
        if mirror:
            raise ValueError(f"{gesture} cannot be mirrored: its mirror image is another gesture")
        mirror = False
        handedness = None
    else:
        mirror = bool(rng.random() < 0.5) if mirror is None else mirror
        handedness = None
    if reverse is None:
        reverse = bool(rng.random() < diver.reverse_prob)
    if rotation_deg is None:
        rotation_deg = float(rng.uniform(0.0, 360.0))
    if size_px is None:
        size_px = diver.size_px * (1.0 if clean else math.exp(rng.normal(0.0, 0.15)))

    if mirror:
        shape = shape * np.array([-1.0, 1.0])
    if reverse:
        shape = shape[::-1]
    if not clean:
        # The diver's habitual stretch and slant (det > 0: keeps handedness) and a
        # misplaced vertex now and then.
        shape = shape @ np.array([[diver.aspect, diver.shear], [0.0, 1.0 / diver.aspect]]).T
        shape = shape + rng.normal(0.0, diver.vertex_jitter, shape.shape)
    shape = _rotate(shape, rotation_deg)
    pixels, origin, size_px = _place(rng, shape, size_px, diver.card_side_px, frame, centre)
    bows = np.zeros(len(pixels) - 1) if clean else rng.normal(0.0, diver.bow, len(pixels) - 1)
    strokes = [_bowed(pixels[i], pixels[i + 1], float(bows[i])) for i in range(len(pixels) - 1)]
    li = (rng.random() < diver.lead_in_prob) if lead_in is None else lead_in
    lo = (rng.random() < diver.lead_out_prob) if lead_out is None else lead_out
    obs, start, duration = _render(
        rng, diver, strokes, corners=True, clean=clean, fps=fps, frame=frame, origin=origin, t0=t0,
        lead_in=bool(li and not clean), lead_out=bool(lo and not clean),
        origin_marker=origin_marker, free_marker=free_marker, seg_speed_px=diver.speed * size_px,
    )
    return Drawing(
        observation=obs, gesture=gesture, handedness=handedness, mirrored=bool(mirror),
        reversed=bool(reverse), rotation_deg=float(rotation_deg) % 360.0, size_px=float(size_px),
        centre=_bbox_centre(pixels), duration_s=duration,
        card_side_px=diver.card_side_px, fps=fps, origin_marker=origin_marker, free_marker=free_marker,
        vertices_px=pixels, start_s=start,
    )


def draw(
    gesture: str,
    rng: np.random.Generator,
    diver: SimulatedDiver | None = None,
    *,
    origin_marker: int = 0,
    free_marker: int = 1,
    **options: object,
) -> Observation:
    """Just the observation of :func:`simulate` (same options)."""
    return simulate(
        gesture, rng, diver, origin_marker=origin_marker, free_marker=free_marker, **options  # type: ignore[arg-type]
    ).observation


def _noise_shape(kind: str, rng: np.random.Generator) -> tuple[list[np.ndarray], bool]:
    """A non-gesture in the unit box (y up): (strokes, has corners)."""
    if kind == "circle":
        turns = rng.uniform(0.9, 1.4)
        a = rng.uniform(0, 2 * math.pi) + np.linspace(0.0, 2 * math.pi * turns, 80) * rng.choice([-1, 1])
        ecc = rng.uniform(0.75, 1.0)
        return [np.column_stack([np.cos(a), ecc * np.sin(a)])], False
    if kind == "spiral":
        a = np.linspace(0.0, 2 * math.pi * rng.uniform(1.5, 2.5), 120)
        r = np.linspace(0.2, 1.0, len(a))
        return [np.column_stack([r * np.cos(a), r * np.sin(a)])], False
    if kind == "near_line":
        # A nearly straight stroke, sometimes there and back again.
        a, b = np.array([0.0, 0.0]), np.array([1.0, rng.normal(0.0, 0.04)])
        strokes = [_bowed(a, b, float(rng.normal(0.0, 0.05)))]
        if rng.random() < 0.5:
            strokes.append(_bowed(b, a + rng.normal(0.0, 0.04, 2), float(rng.normal(0.0, 0.05))))
        return strokes, True
    if kind == "wander":
        # Aimless, tangled movement: many short random steps, so that the whole is no shape
        # of the vocabulary (a walk of a few long steps could be a half arrow or a two).
        knots = int(rng.integers(24, 36))
        steps = np.cumsum(rng.normal(0.0, 1.0, (knots, 2)), axis=0)
        t = np.linspace(0, knots - 1, 8 * knots)
        k = np.arange(knots)
        return [np.column_stack([np.interp(t, k, steps[:, 0]), np.interp(t, k, steps[:, 1])])], False
    # scribble: a smooth curve through many random points (Catmull-Rom)
    ctrl = rng.uniform(0.0, 1.0, (int(rng.integers(7, 12)), 2))
    p = np.vstack([ctrl[:1], ctrl, ctrl[-1:]])
    s = np.linspace(0.0, 1.0, 12)[:, None]
    out = []
    for i in range(1, len(p) - 2):
        p0, p1, p2, p3 = p[i - 1], p[i], p[i + 1], p[i + 2]
        out.append(
            0.5 * ((2 * p1) + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s**2
                   + (-p0 + 3 * p1 - 3 * p2 + p3) * s**3)
        )
    return [np.vstack(out)], False


def simulate_noise(
    rng: np.random.Generator,
    diver: SimulatedDiver | None = None,
    *,
    kind: str | None = None,
    origin_marker: int = 0,
    free_marker: int = 1,
    fps: float = 30.0,
    frame: tuple[int, int] = FRAME,
    centre: tuple[float, float] | None = None,
    size_px: float | None = None,
    t0: float = 0.0,
) -> Drawing:
    """A non-gesture (scribble, near-line, circle, spiral, wander) with the same imperfections."""
    if diver is None:
        diver = SimulatedDiver.random(rng)
    if kind is None:
        kind = str(rng.choice(NOISE_KINDS))
    if kind not in NOISE_KINDS:
        raise ValueError(f"unknown non-gesture {kind!r}; expected one of {', '.join(NOISE_KINDS)}")
    strokes, corners = _noise_shape(kind, rng)
    rot = float(rng.uniform(0.0, 360.0))
    allpts = np.vstack(strokes)
    lengths = [len(s) for s in strokes]
    allpts = (allpts - allpts.min(axis=0)) / max(float(np.ptp(allpts, axis=0).max()), 1e-9)
    rotated = _rotate(allpts, rot)
    if size_px is None:
        size_px = diver.size_px * math.exp(rng.normal(0.0, 0.15))
    pixels, origin, size_px = _place(rng, rotated, size_px, diver.card_side_px, frame, centre)
    parts = np.split(pixels, np.cumsum(lengths)[:-1])
    obs, start, duration = _render(
        rng, diver, parts, corners=corners, clean=False, fps=fps, frame=frame, origin=origin, t0=t0,
        lead_in=bool(rng.random() < diver.lead_in_prob), lead_out=bool(rng.random() < diver.lead_out_prob),
        origin_marker=origin_marker, free_marker=free_marker, seg_speed_px=diver.speed * size_px,
    )
    return Drawing(
        observation=obs, gesture="_noise", kind=kind, rotation_deg=rot, size_px=float(size_px),
        centre=_bbox_centre(pixels), duration_s=duration,
        card_side_px=diver.card_side_px, fps=fps, origin_marker=origin_marker, free_marker=free_marker,
        vertices_px=pixels, start_s=start,
    )


def draw_noise(
    rng: np.random.Generator, diver: SimulatedDiver | None = None, **options: object
) -> Observation:
    """Just the observation of :func:`simulate_noise` (same options)."""
    return simulate_noise(rng, diver, **options).observation  # type: ignore[arg-type]


def _manifest_row(d: Drawing, rel: str, user: str) -> dict[str, str]:
    return {
        "path": rel, "user": user, "gesture": d.gesture, "kind": d.kind,
        "handedness": d.handedness or "", "mirrored": str(int(d.mirrored)), "reversed": str(int(d.reversed)),
        "rotation_deg": f"{d.rotation_deg:.3f}", "orientation_deg": f"{d.orientation_deg:.3f}",
        "size_px": f"{d.size_px:.3f}",
        "duration_s": f"{d.duration_s:.4f}", "card_side_px": f"{d.card_side_px:.3f}", "fps": f"{d.fps:g}",
    }


def generate_dataset(
    root: str | Path,
    *,
    users: int = 6,
    samples_per_gesture: int = 10,
    noise_per_user: int = 5,
    seed: int = 0,
    fps: float = 30.0,
) -> None:
    """Write ``<root>/<user>/<gesture>/<n>.csv`` and ``<root>/<user>/_noise/<n>.csv``.

    Users are ``diver01`` ... with traits from :meth:`SimulatedDiver.random`. Each user's
    samples come from their own generator seeded by ``(seed, user index)``, so a user's
    files do not change when ``users`` grows. ``half_arrow`` samples alternate left and
    right handedness. Ground truth goes to ``<root>/manifest.csv`` (see :func:`read_manifest`).
    """
    r = Path(root)
    r.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, str]] = []
    for u in range(users):
        rng = np.random.default_rng([seed, u])
        name = f"diver{u + 1:02d}"
        diver = SimulatedDiver.random(rng, name)
        for gesture in GESTURE_PATHS:
            for n in range(1, samples_per_gesture + 1):
                hand = ("left" if n % 2 else "right") if gesture == "half_arrow" else None
                d = simulate(gesture, rng, diver, handedness=hand, fps=fps)
                rel = f"{name}/{gesture}/{n:02d}.csv"
                write_csv(d.observation, r / rel)
                rows.append(_manifest_row(d, rel, name))
        for n in range(1, noise_per_user + 1):
            d = simulate_noise(rng, diver, kind=NOISE_KINDS[(n - 1) % len(NOISE_KINDS)], fps=fps)
            rel = f"{name}/_noise/{n:02d}.csv"
            write_csv(d.observation, r / rel)
            rows.append(_manifest_row(d, rel, name))
    with (r / "manifest.csv").open("w", encoding="utf-8", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=MANIFEST_FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def read_manifest(root: str | Path) -> dict[str, dict[str, str]]:
    """``{relative path: row}`` of ``<root>/manifest.csv`` written by :func:`generate_dataset`."""
    with (Path(root) / "manifest.csv").open(encoding="utf-8", newline="") as fh:
        return {row["path"]: row for row in csv.DictReader(fh)}
