"""How a held card is drawn into a rendered scene (:mod:`robochat.vision.render`): the card's
texture (the marker, its white quiet zone and the label), its pinhole projection when tilted,
pasted with motion blur along its velocity, and the diver's forearm reaching for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from robochat.vision.markers import marker_image

__all__ = ["CARD_PX", "Track", "card_quad", "card_texture", "draw_arm", "paste"]


@dataclass(frozen=True, eq=False)
class Track:
    """A held card: marker id, label, times (n,), centre x, y (n, 2), side (px), pose angles."""

    marker: int
    label: str
    times: np.ndarray
    xy: np.ndarray
    side: float
    roll: float
    yaw: float
    pitch: float
    arm_from: tuple[float, float]

    def at(self, t: float) -> tuple[float, float] | None:
        if t < self.times[0] or t > self.times[-1]:
            return None
        return float(np.interp(t, self.times, self.xy[:, 0])), float(np.interp(t, self.times, self.xy[:, 1]))

    def speed(self, t: float, dt: float) -> tuple[float, float]:
        a, b = self.at(max(self.times[0], t - dt)), self.at(min(self.times[-1], t + dt))
        if a is None or b is None:
            return 0.0, 0.0
        return (b[0] - a[0]) / 2.0, (b[1] - a[1]) / 2.0


CARD_PX = 96  # marker pixels on the printed card texture


def card_texture(marker: int, label: str, dictionary: str) -> np.ndarray:
    """A white card (BGR): the marker, a quiet zone of one marker cell... and a label below."""
    m = marker_image(marker, CARD_PX, dictionary)
    quiet = CARD_PX // 4
    label_h = CARD_PX // 3
    h, w = CARD_PX + 2 * quiet + label_h, CARD_PX + 2 * quiet
    card = np.full((h, w), 246, np.uint8)
    card[quiet : quiet + CARD_PX, quiet : quiet + CARD_PX] = m
    font = cv2.FONT_HERSHEY_DUPLEX
    scale = 0.7
    (tw, th), _ = cv2.getTextSize(label, font, scale, 1)
    if tw > w - 8:
        scale *= (w - 8) / tw
        (tw, th), _ = cv2.getTextSize(label, font, scale, 1)
    org = ((w - tw) // 2, quiet + CARD_PX + (label_h + quiet + th) // 2 - 2)
    cv2.putText(card, label, org, font, scale, 30, 1, cv2.LINE_AA)
    return cv2.cvtColor(card, cv2.COLOR_GRAY2BGR)


def card_quad(track: Track, centre: tuple[float, float], tex_shape: tuple[int, ...], width: int) -> np.ndarray:
    """Image corners (4, 2) of the whole card: pinhole projection of a tilted card, its texture
    ``tex_shape`` (h, w) centred on ``centre`` in a frame ``width`` px wide."""
    th, tw = tex_shape[:2]
    quiet = CARD_PX // 4
    k = track.side / CARD_PX  # image px per texture px, at the card's centre
    mx, my = quiet + CARD_PX / 2, quiet + CARD_PX / 2  # the marker centre on the texture
    pts = np.array([[0, 0], [tw, 0], [tw, th], [0, th]], float) - [mx, my]
    yaw, pitch, roll = (math.radians(a) for a in (track.yaw, track.pitch, track.roll))
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    r_yaw = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    r_pitch = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    r_roll = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    p3 = np.column_stack([pts * k, np.zeros(4)]) @ (r_roll @ r_pitch @ r_yaw).T
    f = 2.5 * width  # focal length: a moderate wide angle
    z = f + p3[:, 2]
    return np.column_stack([centre[0] + f * p3[:, 0] / z, centre[1] + f * p3[:, 1] / z])


def paste(frame: np.ndarray, tex: np.ndarray, quad: np.ndarray, blur: tuple[float, float], motion_blur: float) -> None:
    """The card texture ``tex`` warped onto ``quad`` of ``frame`` (in place), blurred along
    its velocity ``blur`` (px per frame) scaled by the water's ``motion_blur``."""
    h, w = frame.shape[:2]
    x0, y0 = np.floor(quad.min(axis=0)).astype(int) - 2
    x1, y1 = np.ceil(quad.max(axis=0)).astype(int) + 2
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if x1 <= x0 or y1 <= y0:
        return
    th, tw = tex.shape[:2]
    src = np.array([[0, 0], [tw, 0], [tw, th], [0, th]], np.float32)
    H = cv2.getPerspectiveTransform(src, (quad - [x0, y0]).astype(np.float32))
    size = (x1 - x0, y1 - y0)
    warped = cv2.warpPerspective(tex, H, size, flags=cv2.INTER_AREA)
    alpha = cv2.warpPerspective(np.full((th, tw), 255, np.uint8), H, size, flags=cv2.INTER_LINEAR)
    vx, vy = blur
    length = math.hypot(vx, vy) * motion_blur
    if length >= 1.5:
        # Motion blur along the card's velocity: what makes a fast card undetectable.
        n = int(min(length, 31)) | 1
        kernel = np.zeros((n, n), np.float32)
        c = n // 2
        ang = math.atan2(vy, vx)
        cv2.line(kernel, (int(c - c * math.cos(ang)), int(c - c * math.sin(ang))),
                 (int(c + c * math.cos(ang)), int(c + c * math.sin(ang))), 1.0, 1)  # fmt: skip
        kernel /= max(kernel.sum(), 1e-6)
        warped = cv2.filter2D(warped, -1, kernel)
        alpha = cv2.filter2D(alpha, -1, kernel)
    roi = frame[y0:y1, x0:x1]
    a = alpha.astype(np.float32)[..., None] / 255.0
    roi[:] = (warped * a + roi * (1.0 - a)).astype(np.uint8)


def draw_arm(frame: np.ndarray, track: Track, quad: np.ndarray) -> None:
    """The diver's forearm (a dark wetsuit) reaching for the card's lower edge."""
    hand = (quad[2] + quad[3]) / 2.0
    start = np.array(track.arm_from, dtype=float)
    d = hand - start
    n = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-6)
    # Tapered: the forearm is nearer the camera than the hand, so it looks wider.
    w_hand, w_arm = 0.22 * track.side, 0.6 * track.side
    poly = np.array([hand + n * w_hand, hand - n * w_hand, start - n * w_arm, start + n * w_arm], np.int32)
    cv2.fillConvexPoly(frame, poly, (52, 46, 40), cv2.LINE_AA)
    ridge = (start + n * w_arm * 0.45, hand + n * w_hand * 0.45)  # a seam catching the light
    cv2.line(frame, tuple(int(v) for v in ridge[0]), tuple(int(v) for v in ridge[1]), (78, 70, 62),
             max(1, int(track.side * 0.05)), cv2.LINE_AA)  # fmt: skip
    cv2.ellipse(frame, tuple(int(v) for v in hand), (max(2, int(w_hand * 1.3)), max(2, int(w_hand))),
                float(np.degrees(np.arctan2(d[1], d[0]))), 0, 360, (40, 38, 44), -1, cv2.LINE_AA)  # fmt: skip
