"""How a simulated diver moves the cards: strokes become a timed trajectory, then an
observation with tremor, drift, drop-outs, lead-in and lead-out (:func:`render`), and with
its ground truth (:func:`film`).

The building blocks: minimum-jerk strokes with a sideways bow (:func:`bowed`), pauses
(:class:`Timeline`), band-limited tremor, slow drift, an entry from the frame edge, and the
placement of a shape in the image (:func:`place`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robochat.gestures.observation import Observation
from robochat.gestures.sim.divers import Drawing, SimulatedDiver

__all__ = ["Timeline", "along", "bbox_centre", "bowed", "film", "place", "render"]


def _min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress (Flash & Hogan 1985): human point-to-point reaching profile."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def along(poly: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc-length fractions ``s`` (shape (n,)) along ``poly`` (shape (m, 2))."""
    seg = np.hypot(*np.diff(poly, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= 0:
        return np.repeat(poly[:1], len(s), axis=0)
    d = s * cum[-1]
    return np.column_stack([np.interp(d, cum, poly[:, 0]), np.interp(d, cum, poly[:, 1])])


def bowed(a: np.ndarray, b: np.ndarray, bow: float, n: int = 24) -> np.ndarray:
    """A straight stroke a -> b with a sideways bow (fraction of its length); shape (n, 2)."""
    s = np.linspace(0.0, 1.0, n)
    d = b - a
    normal = np.array([-d[1], d[0]])
    return a + s[:, None] * d + (bow * np.sin(np.pi * s))[:, None] * normal


@dataclass
class Timeline:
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
                out[sel] = along(poly, _min_jerk((times[sel] - t0) / max(t1 - t0, 1e-9)))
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


def place(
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


def bbox_centre(points: np.ndarray) -> tuple[float, float]:
    c = (points.min(axis=0) + points.max(axis=0)) / 2.0
    return float(c[0]), float(c[1])


def render(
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
    leads, markers = (lead_in, lead_out), (origin_marker, free_marker)
    tl, start, duration = _timeline(
        rng,
        diver,
        strokes,
        corners=corners,
        clean=clean,
        frame=frame,
        origin=origin,
        leads=leads,
        seg_speed_px=seg_speed_px,
    )
    obs = _filmed(rng, diver, tl, clean=clean, fps=fps, frame=frame, origin=origin, t0=t0, markers=markers)
    return obs, start + t0, duration


def film(
    rng: np.random.Generator,
    diver: SimulatedDiver,
    strokes: list[np.ndarray],
    pixels: np.ndarray,
    *,
    origin: np.ndarray,
    size_px: float,
    corners: bool,
    clean: bool,
    leads: tuple[bool, bool],
    fps: float,
    frame: tuple[int, int],
    t0: float,
    markers: tuple[int, int],
    **truth: Any,
) -> Drawing:
    """The strokes of a shape placed at ``pixels`` (its vertices, K x 2 px) rendered
    (:func:`render`) into a :class:`Drawing`, with the ground truth the caller knows
    (``truth``: gesture, kind, handedness ...) and the rest measured here; ``markers``
    (origin, free)."""
    origin_marker, free_marker = markers
    obs, start, duration = render(
        rng,
        diver,
        strokes,
        corners=corners,
        clean=clean,
        fps=fps,
        frame=frame,
        origin=origin,
        t0=t0,
        lead_in=leads[0],
        lead_out=leads[1],
        origin_marker=origin_marker,
        free_marker=free_marker,
        seg_speed_px=diver.speed * size_px,
    )
    return Drawing(
        observation=obs,
        size_px=float(size_px),
        centre=bbox_centre(pixels),
        duration_s=duration,
        card_side_px=diver.card_side_px,
        fps=fps,
        origin_marker=origin_marker,
        free_marker=free_marker,
        vertices_px=pixels,
        start_s=start,
        **truth,
    )


def _timeline(
    rng: np.random.Generator,
    diver: SimulatedDiver,
    strokes: list[np.ndarray],
    *,
    corners: bool,
    clean: bool,
    frame: tuple[int, int],
    origin: np.ndarray,
    leads: tuple[bool, bool],
    seg_speed_px: float,
) -> tuple[Timeline, float, float]:
    """Stage *draw* of :func:`render`: the free card's path in time, the lead-in from the
    frame's edge or the origin card (``leads[0]``), the strokes with the diver's pauses at
    corners, the lead-out (``leads[1]``). Returns it with the gesture's start and duration (s)."""
    lead_in, lead_out = leads
    tl = Timeline()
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
        tl.move(bowed(src, start_pt, float(rng.normal(0.0, 0.1))), float(rng.uniform(0.25, 0.7)))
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
        tl.move(bowed(end_pt, dst, float(rng.normal(0.0, 0.1))), float(rng.uniform(0.25, 0.7)))
    return tl, start, duration


def _filmed(
    rng: np.random.Generator,
    diver: SimulatedDiver,
    tl: Timeline,
    *,
    clean: bool,
    fps: float,
    frame: tuple[int, int],
    origin: np.ndarray,
    t0: float,
    markers: tuple[int, int],
) -> Observation:
    """Stage *film* of :func:`render`: the timeline sampled at ``fps`` beside the origin card,
    with the camera's imperfections unless ``clean``, the cards outside the frame lost, from
    ``t0`` on; ``markers`` (origin, free)."""
    origin_marker, free_marker = markers
    n = int(math.floor(tl.t * fps)) + 1
    times = np.arange(n) / fps
    free = tl.sample(times)
    org = np.repeat(origin[None, :], n, axis=0)
    keep_free = np.ones(n, dtype=bool)
    keep_org = np.ones(n, dtype=bool)
    if not clean:
        free, org, keep_free, keep_org = _imperfect(rng, diver, free, org, fps, frame)
    w, h = frame
    keep_free &= (free[:, 0] >= 0) & (free[:, 0] < w) & (free[:, 1] >= 0) & (free[:, 1] < h)
    keep_org &= (org[:, 0] >= 0) & (org[:, 0] < w) & (org[:, 1] >= 0) & (org[:, 1] < h)
    tt = times + t0
    return Observation.from_tracks(
        {
            origin_marker: np.column_stack([tt[keep_org], org[keep_org]]),
            free_marker: np.column_stack([tt[keep_free], free[keep_free]]),
        },
        side={origin_marker: diver.card_side_px, free_marker: diver.card_side_px},
    )


def _imperfect(
    rng: np.random.Generator,
    diver: SimulatedDiver,
    free: np.ndarray,
    org: np.ndarray,
    fps: float,
    frame: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The tracks (n, 2) of the free and the origin card as a camera sees them: tremor,
    detection noise, drift, camera roll and zoom, and the frames where the detector loses
    each card (motion blur, short occlusions). Returns the tracks and which frames keep them."""
    n = len(free)
    keep_free = np.ones(n, dtype=bool)
    keep_org = np.ones(n, dtype=bool)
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
    return free, org, keep_free, keep_org
