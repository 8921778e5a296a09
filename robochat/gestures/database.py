"""Gesture databases: trained references in a versioned JSON file (paper section IV-F).

Schema ``robochat.gestures/1``::

    {
      "schema": "robochat.gestures/1",
      "config": {ICPConfig fields: the pre-processing the references were made with},
      "threshold": 0.003,                 # acceptance threshold on the symmetric error
      "thresholds": {"half_arrow": 0.001}, # per-gesture thresholds below it (optional)
      "max_ratio": 0.5,                   # ... and on error / runner-up error
      "gestures": ["triangle", ...],      # vocabulary order
      "handed": ["half_arrow"],           # gestures whose mirror image is reported as handedness
      "references": [
        {"gesture": "triangle", "source": "diver01/triangle/03.csv",
         "variants": ["identity", "rot180", ...],   # admissible variants
         "frame_angle": 12.5, "frame_mirrored": false,  # the reference's axis in the
                                                        # gesture's canonical frame (degrees)
         "points": [[x, y, t], ...]}      # pre-processed (IV-A), shape (P, 3)
      ],
      "decisions": [{"gesture": "two", "variant": "mirror", "other": "five",
                     "error": 0.01, "own": 0.02, "action": "disabled"}],
      "acceptance": {"depth": 2, "models": {"half_arrow": {   # optional: the acceptance
          "features": ["log_error", ...], "mean": [...], "scale": [...],   # model, per gesture
          "weights": [...], "bias": 0.1, "cut": 0.4}}},     # (robochat.gestures.acceptance)
      "meta": {...}                      # free-form: how the database was trained
    }

A gesture with an acceptance model is accepted by its model's score, one without by its
threshold; a :class:`~robochat.gestures.recognizer.Recognizer` given an explicit threshold
uses thresholds only.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robochat.errors import DataFileError, RoboChatError, SourceError
from robochat.fileio import finite_number, read_text, write_text_atomic
from robochat.gestures.acceptance import AcceptanceModel
from robochat.gestures.config import ICPConfig
from robochat.gestures.variants import VARIANTS

__all__ = ["SCHEMA", "Decision", "GestureDatabase", "Reference"]

SCHEMA = "robochat.gestures/1"

#: Pre-processed clouds are centred and scaled to about unit size; far larger coordinates
#: (a file's points scaled by 1e300, say) would overflow the squared distances of matching.
_MAX_COORDINATE = 1e6
#: Counts in the config (points, iterations, cap ...) beyond this would make one
#: recognition take minutes: a file cannot ask for that.
_MAX_COUNT = 100_000
_CONFIG_WORDS = {
    "time_mode": ("time", "arclength"),
    "aspect": ("unit", "keep"),
    "init": ("none", "procrustes"),
    "vertex_evidence": ("weighed", "icp"),
}


def _number(value: Any, what: str, *, positive: bool = False, signed: bool = False) -> float:
    """A finite JSON number (not a boolean): > 0 when ``positive``, any sign when ``signed``,
    else >= 0."""
    if not finite_number(value):
        shown = repr(value) if isinstance(value, str) else str(value)  # "0.5" the text, not 0.5 the number
        raise ValueError(f"{what} must be a finite number, got {shown[:40]}")
    if signed:
        return float(value)
    if value < 0 or (positive and value == 0):
        raise ValueError(f"{what} must be {'> 0' if positive else '>= 0'}, got {value!r}")
    return float(value)


def _measured(value: Any) -> float:
    """A recorded error of a training decision: a number, infinite when nothing matched."""
    if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
        raise ValueError
    return float(value)


def _check_config(config: ICPConfig) -> None:
    """Every resolved config field of the type and range its default has."""
    base = ICPConfig(method=config.method).resolved()
    for name in ICPConfig.__dataclass_fields__:
        value, like = getattr(config, name), getattr(base, name)
        what = f"config.{name}"
        if isinstance(like, bool):
            if not isinstance(value, bool):
                raise ValueError(f"{what} must be true or false, got {value!r}")
        elif isinstance(like, int):
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= _MAX_COUNT:
                raise ValueError(f"{what} must be a whole number from 0 to {_MAX_COUNT}, got {value!r}")
        elif isinstance(like, float):
            _number(value, what)
        elif name in _CONFIG_WORDS and value not in _CONFIG_WORDS[name]:
            raise ValueError(f"{what} must be one of {', '.join(_CONFIG_WORDS[name])}, got {value!r}")


@dataclass(frozen=True, eq=False)
class Reference:
    """One trained reference: a pre-processed cloud (P, 3) of x, y, t and its admissible variants."""

    gesture: str
    points: np.ndarray
    variants: tuple[str, ...] = VARIANTS
    source: str = ""
    frame_angle: float = 0.0
    frame_mirrored: bool = False

    def to_json(self) -> dict[str, Any]:
        return {
            "gesture": self.gesture,
            "source": self.source,
            "variants": list(self.variants),
            "frame_angle": round(float(self.frame_angle), 4),
            "frame_mirrored": bool(self.frame_mirrored),
            "points": [[round(float(v), 5) for v in row] for row in self.points],
        }


@dataclass(frozen=True)
class Decision:
    """A variant-admissibility decision taken at training (IV-B, issue 4 step 2)."""

    gesture: str
    variant: str
    other: str
    error: float
    own: float
    action: str  # "disabled" or "handedness"

    def to_json(self) -> dict[str, Any]:
        return {
            "gesture": self.gesture,
            "variant": self.variant,
            "other": self.other,
            "error": round(float(self.error), 6),
            "own": round(float(self.own), 6) if math.isfinite(self.own) else None,
            "action": self.action,
        }


@dataclass(frozen=True, eq=False)
class GestureDatabase:
    """References, the pre-processing they were made with, and the acceptance threshold."""

    references: tuple[Reference, ...]
    config: ICPConfig = field(default_factory=ICPConfig)
    threshold: float = 0.003
    thresholds: dict[str, float] = field(default_factory=dict)
    max_ratio: float = 1.0
    gestures: tuple[str, ...] = ()
    handed: frozenset[str] = frozenset()
    decisions: tuple[Decision, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)
    acceptance: AcceptanceModel | None = None

    def __post_init__(self) -> None:
        if not self.gestures:
            names: list[str] = []
            for r in self.references:
                if r.gesture not in names:
                    names.append(r.gesture)
            object.__setattr__(self, "gestures", tuple(names))

    def threshold_for(self, gesture: str) -> float:
        """The acceptance threshold of one gesture (its own when training lowered it)."""
        return self.thresholds.get(gesture, self.threshold)

    def by_gesture(self, gesture: str) -> tuple[Reference, ...]:
        return tuple(r for r in self.references if r.gesture == gesture)

    def to_json(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA,
            "config": self.config.to_dict(),
            # 10 significant digits: the last bits differ between compiled and numpy matching.
            "threshold": float(f"{self.threshold:.10g}"),
            "thresholds": {g: float(f"{v:.10g}") for g, v in self.thresholds.items()},
            "max_ratio": float(self.max_ratio),
            "gestures": list(self.gestures),
            "handed": sorted(self.handed),
            "references": [r.to_json() for r in self.references],
            "decisions": [d.to_json() for d in self.decisions],
            **({"acceptance": self.acceptance.to_json()} if self.acceptance is not None else {}),
            "meta": self.meta,
        }

    def save(self, path: str | Path) -> None:
        """Write the database atomically (a full disk or Ctrl-C leaves the old file whole),
        creating its folder; a :class:`SourceError` names the file when it cannot be written."""
        p = Path(path)
        text = json.dumps(self.to_json(), indent=1) + "\n"
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SourceError(f"{p}: cannot write: cannot make the folder {p.parent} ({exc.strerror or exc})") from exc
        write_text_atomic(p, text)

    @classmethod
    def load(cls, path: str | Path) -> GestureDatabase:
        """Read a database. Raises :class:`DataFileError` naming the file and what is wrong."""
        p = Path(path)
        try:
            data = json.loads(read_text(p, "the gesture database"))
        except json.JSONDecodeError as exc:
            raise DataFileError(f"not JSON ({exc.msg})", path=str(p), line=exc.lineno) from None
        return cls.from_json(data, name=str(p))

    @classmethod
    def from_json(cls, data: Any, *, name: str = "<database>") -> GestureDatabase:
        """Check and build a database from its JSON; :class:`DataFileError` naming ``name`` and
        the key that is wrong. Stages: the config, each reference, the thresholds, the
        decisions, the lists and ``meta``, the acceptance model."""

        def bad(msg: str) -> DataFileError:
            return DataFileError(msg, path=name)

        if not isinstance(data, dict):
            raise bad("expected a JSON object with a 'schema' key")
        schema = data.get("schema")
        if schema != SCHEMA:
            raise bad(f"schema is {schema!r}; expected {SCHEMA!r}")
        config = _config_of(data, bad)
        refs_raw = data.get("references")
        if not isinstance(refs_raw, list) or not refs_raw:
            raise bad("'references' must be a non-empty list")
        refs = [_reference_of(r, f"references[{i}]", bad) for i, r in enumerate(refs_raw)]
        threshold, max_ratio, thresholds = _numbers_of(data, bad)
        decisions = _decisions_of(data, bad)
        gestures_raw, handed_raw, meta = data.get("gestures", []), data.get("handed", []), data.get("meta", {})
        for key, value in (("gestures", gestures_raw), ("handed", handed_raw)):
            if not isinstance(value, list) or not all(isinstance(g, str) for g in value):
                raise bad(f"'{key}' must be a list of gesture names")
        if not isinstance(meta, dict):
            raise bad("'meta' must be an object")
        gestures = tuple(gestures_raw)
        missing = sorted({r.gesture for r in refs} - set(gestures)) if gestures else []
        if missing:
            raise bad(f"references of gestures {missing} not listed in 'gestures'")
        return cls(
            references=tuple(refs),
            config=config,
            threshold=threshold,
            thresholds=thresholds,
            max_ratio=max_ratio,
            gestures=gestures,
            handed=frozenset(handed_raw),
            decisions=tuple(decisions),
            meta=dict(meta),
            acceptance=_acceptance_of(data, set(gestures) or {r.gesture for r in refs}, bad),
        )


_Bad = Callable[[str], DataFileError]


def _config_of(data: dict[str, Any], bad: _Bad) -> ICPConfig:
    cfg_raw = data.get("config", {})
    if not isinstance(cfg_raw, dict):
        raise bad("'config' must be an object")
    known = set(ICPConfig.__dataclass_fields__)
    unknown = sorted(set(cfg_raw) - known)
    if unknown:
        raise bad(f"unknown config keys {unknown}; expected some of {sorted(known)}")
    # Databases written before the shape terms were calibrated without them.
    cfg_raw = {"aligned_weight": 0.0, "direction_weight": 0.0, **cfg_raw}
    try:
        config = ICPConfig(**cfg_raw).resolved()
        _check_config(config)
    except (TypeError, ValueError, RoboChatError) as exc:
        raise bad(f"bad config: {exc}") from None
    return config


def _points_of(r: dict[str, Any], where: str, bad: _Bad) -> np.ndarray:
    raw_pts = r.get("points")
    if not isinstance(raw_pts, list) or not all(
        isinstance(row, list) and all(isinstance(v, int | float) and not isinstance(v, bool) for v in row)
        for row in raw_pts
    ):
        raise bad(f"{where}: 'points' must be a list of [x, y, t] numbers")
    try:
        pts = np.asarray(raw_pts, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise bad(f"{where}: 'points' must be a list of [x, y, t]") from None
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3 or not np.all(np.isfinite(pts)):
        raise bad(f"{where}: 'points' must be at least 3 finite [x, y, t] rows")
    if float(np.abs(pts).max()) > _MAX_COORDINATE:
        raise bad(f"{where}: 'points' must be pre-processed (|coordinates| <= {_MAX_COORDINATE:g})")
    return pts


def _reference_of(r: Any, where: str, bad: _Bad) -> Reference:
    if not isinstance(r, dict) or not isinstance(r.get("gesture"), str):
        raise bad(f"{where}: expected an object with a 'gesture' name")
    pts = _points_of(r, where, bad)
    variants_raw = r.get("variants", list(VARIANTS))
    if not isinstance(variants_raw, list) or not all(isinstance(v, str) for v in variants_raw):
        raise bad(f"{where}: 'variants' must be a list of names, got {variants_raw!r}")
    variants = tuple(variants_raw)
    wrong = [v for v in variants if v not in VARIANTS]
    if wrong or not variants:
        raise bad(f"{where}: unknown variants {wrong}; expected some of {list(VARIANTS)}")
    source, mirrored = r.get("source", ""), r.get("frame_mirrored", False)
    if not isinstance(source, str) or not isinstance(mirrored, bool):
        raise bad(f"{where}: 'source' must be a string and 'frame_mirrored' true or false")
    try:
        angle = _number(r.get("frame_angle", 0.0), f"{where}.frame_angle (degrees)", signed=True)
    except ValueError as exc:
        raise bad(str(exc)) from None
    return Reference(
        gesture=r["gesture"], points=pts, variants=variants, source=source, frame_angle=angle, frame_mirrored=mirrored
    )


def _numbers_of(data: dict[str, Any], bad: _Bad) -> tuple[float, float, dict[str, float]]:
    """The global threshold, the ratio test and the per-gesture thresholds."""
    try:
        threshold = _number(data.get("threshold", 0.003), "'threshold'", positive=True)
        max_ratio = _number(data.get("max_ratio", 1.0), "'max_ratio'", positive=True)
        per_raw = data.get("thresholds", {})
        if not isinstance(per_raw, dict):
            raise ValueError(f"'thresholds' must map gesture names to numbers, got {per_raw!r}")
        thresholds = {str(g): _number(v, f"thresholds.{g}", positive=True) for g, v in per_raw.items()}
    except ValueError as exc:
        raise bad(str(exc)) from None
    return threshold, max_ratio, thresholds


def _decisions_of(data: dict[str, Any], bad: _Bad) -> list[Decision]:
    decisions_raw = data.get("decisions", [])
    if not isinstance(decisions_raw, list):
        raise bad("'decisions' must be a list")
    decisions = []
    for d in decisions_raw:
        try:
            if not isinstance(d, dict) or not all(
                isinstance(d.get(k), str) for k in ("gesture", "variant", "other", "action")
            ):
                raise ValueError
            own = d.get("own")
            error, own_v = _measured(d.get("error")), _measured(own) if own is not None else math.inf
            decisions.append(Decision(d["gesture"], d["variant"], d["other"], error, own_v, d["action"]))
        except ValueError:
            raise bad(f"bad decision entry {str(d)[:200]}") from None
    return decisions


def _acceptance_of(data: dict[str, Any], known_g: set[str], bad: _Bad) -> AcceptanceModel | None:
    if data.get("acceptance") is None:
        return None
    try:
        acceptance = AcceptanceModel.from_json(data["acceptance"])
    except ValueError as exc:
        raise bad(str(exc)) from None
    stray = sorted(set(acceptance.models) - known_g)
    if stray:
        raise bad(f"acceptance models of gestures {stray} that the database does not have")
    return acceptance
