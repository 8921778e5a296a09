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
      "meta": {...}                      # free-form: how the database was trained
    }
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robochat.errors import DataFileError
from robochat.fileio import read_text
from robochat.gestures.icp import ICPConfig
from robochat.gestures.variants import VARIANTS

__all__ = ["SCHEMA", "Decision", "GestureDatabase", "Reference"]

SCHEMA = "robochat.gestures/1"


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
            "meta": self.meta,
        }

    def save(self, path: str | Path) -> None:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(self.to_json(), indent=1) + "\n", encoding="utf-8")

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
        def bad(msg: str) -> DataFileError:
            return DataFileError(msg, path=name)

        if not isinstance(data, dict):
            raise bad("expected a JSON object with a 'schema' key")
        schema = data.get("schema")
        if schema != SCHEMA:
            raise bad(f"schema is {schema!r}; expected {SCHEMA!r}")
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
        except (TypeError, ValueError) as exc:
            raise bad(f"bad config: {exc}") from None
        refs_raw = data.get("references")
        if not isinstance(refs_raw, list) or not refs_raw:
            raise bad("'references' must be a non-empty list")
        refs = []
        for i, r in enumerate(refs_raw):
            where = f"references[{i}]"
            if not isinstance(r, dict) or not isinstance(r.get("gesture"), str):
                raise bad(f"{where}: expected an object with a 'gesture' name")
            try:
                pts = np.asarray(r.get("points"), dtype=float)
            except (TypeError, ValueError):
                raise bad(f"{where}: 'points' must be a list of [x, y, t]") from None
            if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3 or not np.all(np.isfinite(pts)):
                raise bad(f"{where}: 'points' must be at least 3 finite [x, y, t] rows")
            variants = tuple(r.get("variants", VARIANTS))
            wrong = [v for v in variants if v not in VARIANTS]
            if wrong or not variants:
                raise bad(f"{where}: unknown variants {wrong}; expected some of {list(VARIANTS)}")
            refs.append(
                Reference(
                    gesture=r["gesture"],
                    points=pts,
                    variants=variants,
                    source=str(r.get("source", "")),
                    frame_angle=float(r.get("frame_angle", 0.0)),
                    frame_mirrored=bool(r.get("frame_mirrored", False)),
                )
            )
        try:
            threshold = float(data.get("threshold", 0.003))
            max_ratio = float(data.get("max_ratio", 1.0))
        except (TypeError, ValueError):
            raise bad("'threshold' and 'max_ratio' must be numbers") from None
        if not (threshold > 0 and max_ratio > 0):
            raise bad("'threshold' and 'max_ratio' must be > 0")
        per_raw = data.get("thresholds", {})
        try:
            thresholds = {str(g): float(v) for g, v in dict(per_raw).items()}
        except (TypeError, ValueError):
            raise bad("'thresholds' must map gesture names to numbers") from None
        decisions = []
        for d in data.get("decisions", []):
            try:
                own = d.get("own")
                decisions.append(
                    Decision(
                        str(d["gesture"]), str(d["variant"]), str(d["other"]), float(d["error"]),
                        float(own) if own is not None else math.inf, str(d["action"]),
                    )
                )
            except (KeyError, TypeError, ValueError):
                raise bad(f"bad decision entry {d!r}") from None
        gestures = tuple(data.get("gestures", ()))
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
            handed=frozenset(data.get("handed", ())),
            decisions=tuple(decisions),
            meta=dict(data.get("meta", {})),
        )
