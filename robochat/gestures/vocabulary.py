"""From recognised gestures to RoboChat tokens (paper section V: features become parameters).

A vocabulary file (TOML, ``gestures/vocabulary.toml`` ships the default) maps each gesture
to the tokens it emits and each feature to a parameter through quantisation::

    schema = "robochat.vocabulary/1"
    card_side_px = 60            # converts a size in pixels to card units when needed

    [gestures.triangle]
    emit = ["MOVE_FORWARD"]
    parameters = [
      { parameter = "SPEED", feature = "size", bins = [2.5, 4.0], values = [0.2, 0.5, 1.0] },
      { parameter = "DURATION", feature = "duration", step = 1, min = 1, max = 9 },
    ]

    [gestures.half_arrow]
    by_handedness = { left = ["TURN_LEFT"], right = ["TURN_RIGHT"] }
    parameters = [{ parameter = "ANGLE", feature = "orientation", step = 45, wrap = 360 }]

A parameter quantises its feature either by ``bins`` (ascending upper edges; ``values`` has
one more entry than ``bins``) or by ``step`` (nearest multiple, optional ``wrap``, ``min``,
``max``). Emitted tokens are ordinary RoboChat tokens: each parameter as its digit tokens
(``POINT`` for the decimal point) then the parameter name, then the gesture's tokens, e.g.
``("9", "0", "ANGLE", "TURN_LEFT")``.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from robochat.errors import DataFileError, SourceError
from robochat.fileio import finite_number
from robochat.gestures.features import Features

__all__ = ["SCHEMA", "Parameter", "Vocabulary", "default_vocabulary", "load_vocabulary", "number_tokens"]



class Recognised(Protocol):
    """What :meth:`Vocabulary.tokens_for` reads of a recognition
    (:class:`robochat.gestures.result.Recognition`, which imports this module for its
    ``tokens()``: a protocol here keeps the two modules free of a circle)."""

    @property
    def gesture(self) -> str | None: ...

    @property
    def features(self) -> Features | None: ...

    def __bool__(self) -> bool: ...


SCHEMA = "robochat.vocabulary/1"
FEATURES = ("size", "orientation", "duration")
_TOKEN = re.compile(r"^[A-Z][A-Z0-9_]*$|^[0-9]$")


def number_tokens(value: float) -> tuple[str, ...]:
    """RoboChat digit tokens of a non-negative number: 90 -> 9 0; 0.5 -> 0 POINT 5."""
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"cannot say {value!r} with digit tokens; expected a finite number >= 0")
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    out: list[str] = []
    for ch in text:
        out.append("POINT" if ch == "." else ch)
    return tuple(out)


@dataclass(frozen=True)
class Parameter:
    """One feature -> parameter mapping of a gesture."""

    parameter: str
    feature: str
    bins: tuple[float, ...] = ()
    values: tuple[float, ...] = ()
    step: float | None = None
    wrap: float | None = None
    minimum: float | None = None
    maximum: float | None = None

    def quantise(self, x: float) -> float:
        if self.step is not None:
            if self.wrap:
                x = x % self.wrap
            q = round(x / self.step) * self.step
            if self.wrap:
                q = q % self.wrap
            if self.minimum is not None:
                q = max(q, self.minimum)
            if self.maximum is not None:
                q = min(q, self.maximum)
            return float(q)
        for edge, value in zip(self.bins, self.values, strict=False):
            if x < edge:
                return float(value)
        return float(self.values[-1])


@dataclass(frozen=True)
class GestureTokens:
    emit: tuple[str, ...]
    by_handedness: Mapping[str, tuple[str, ...]]
    parameters: tuple[Parameter, ...]


@dataclass(frozen=True)
class Vocabulary:
    """Gesture -> tokens. ``tokens_for`` is the one call most users need."""

    gestures: Mapping[str, GestureTokens]
    card_side_px: float = 60.0
    source: str = "<vocabulary>"

    def feature_value(self, features: Features, name: str) -> float:
        if name == "size":
            return features.size if features.size_unit == "card" else features.size / self.card_side_px
        return float(getattr(features, name))

    def tokens_for(self, recognition: Recognised) -> tuple[str, ...]:
        """The RoboChat tokens a recognition emits; empty for a rejection or an unmapped gesture."""
        if not recognition or recognition.gesture is None or recognition.gesture not in self.gestures:
            return ()
        g = self.gestures[recognition.gesture]
        f = recognition.features
        action = g.emit
        if g.by_handedness:
            hand = f.handedness if f else None
            action = g.by_handedness.get(hand or "", g.emit)
            if not action:
                return ()
        out: list[str] = []
        if f is not None:
            for p in g.parameters:
                out.extend(number_tokens(p.quantise(self.feature_value(f, p.feature))))
                out.append(p.parameter)
        out.extend(action)
        return tuple(out)


def _tokens(v: Any, where: str, name: str) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(t, str) and _TOKEN.match(t) for t in v):
        raise DataFileError(f"{where}: expected a list of RoboChat tokens (e.g. [\"TURN_LEFT\"])", path=name)
    return tuple(v)


def _number(v: Any, where: str, name: str) -> float:
    if not finite_number(v):
        raise DataFileError(f"{where}: expected a number, got {v!r}", path=name)
    return float(v)


def _parameter(raw: Any, where: str, name: str) -> Parameter:
    if not isinstance(raw, dict):
        raise DataFileError(f"{where}: expected a table with parameter and feature", path=name)
    allowed = {"parameter", "feature", "bins", "values", "step", "wrap", "min", "max"}
    extra = sorted(set(raw) - allowed)
    if extra:
        raise DataFileError(f"{where}: unknown keys {extra}; expected some of {sorted(allowed)}", path=name)
    par = raw.get("parameter")
    if not isinstance(par, str) or not _TOKEN.match(par):
        raise DataFileError(f"{where}: 'parameter' must be a RoboChat parameter token (ANGLE, SPEED ...)", path=name)
    feat = raw.get("feature")
    if feat not in FEATURES:
        raise DataFileError(f"{where}: feature {feat!r}; expected one of {list(FEATURES)}", path=name)
    if "step" in raw:
        step = _number(raw["step"], f"{where}.step", name)
        if step <= 0:
            raise DataFileError(f"{where}.step: must be > 0", path=name)
        opt = {k: _number(raw[k], f"{where}.{k}", name) if k in raw else None for k in ("wrap", "min", "max")}
        if "bins" in raw or "values" in raw:
            raise DataFileError(f"{where}: give either step or bins/values, not both", path=name)
        return Parameter(par, feat, step=step, wrap=opt["wrap"], minimum=opt["min"], maximum=opt["max"])
    bins = raw.get("bins")
    values = raw.get("values")
    if not isinstance(bins, list) or not isinstance(values, list):
        raise DataFileError(f"{where}: needs 'step', or 'bins' and 'values' lists", path=name)
    b = tuple(_number(x, f"{where}.bins", name) for x in bins)
    v = tuple(_number(x, f"{where}.values", name) for x in values)
    if len(v) != len(b) + 1:
        raise DataFileError(
            f"{where}: {len(b)} bins need {len(b) + 1} values, got {len(v)}", path=name
        )
    if any(y <= x for x, y in zip(b, b[1:], strict=False)):
        raise DataFileError(f"{where}.bins: edges must be ascending", path=name)
    if any(x < 0 for x in v):
        raise DataFileError(f"{where}.values: must be >= 0 (digit tokens cannot say a sign)", path=name)
    return Parameter(par, feat, bins=b, values=v)


def parse_vocabulary(data: Mapping[str, Any], name: str = "<vocabulary>") -> Vocabulary:
    """Build a vocabulary from parsed TOML. Raises :class:`DataFileError` naming what is wrong."""
    if data.get("schema") != SCHEMA:
        raise DataFileError(f"schema is {data.get('schema')!r}; expected {SCHEMA!r}", path=name)
    extra = sorted(set(data) - {"schema", "card_side_px", "gestures"})
    if extra:
        raise DataFileError(f"unknown top-level keys {extra}", path=name)
    card = _number(data.get("card_side_px", 60.0), "card_side_px", name)
    if card <= 0:
        raise DataFileError("card_side_px must be > 0", path=name)
    gestures = data.get("gestures")
    if not isinstance(gestures, dict) or not gestures:
        raise DataFileError("expected [gestures.<name>] tables", path=name)
    out: dict[str, GestureTokens] = {}
    for g, raw in gestures.items():
        where = f"gestures.{g}"
        if not isinstance(raw, dict):
            raise DataFileError(f"{where}: expected a table", path=name)
        extra = sorted(set(raw) - {"emit", "by_handedness", "parameters"})
        if extra:
            raise DataFileError(f"{where}: unknown keys {extra}; expected emit, by_handedness, parameters", path=name)
        emit = _tokens(raw.get("emit", []), f"{where}.emit", name)
        hand_raw = raw.get("by_handedness", {})
        if not isinstance(hand_raw, dict) or not set(hand_raw) <= {"left", "right"}:
            raise DataFileError(f"{where}.by_handedness: expected a table with keys left and right", path=name)
        hand = {k: _tokens(v, f"{where}.by_handedness.{k}", name) for k, v in hand_raw.items()}
        params_raw = raw.get("parameters", [])
        if not isinstance(params_raw, list):
            raise DataFileError(f"{where}.parameters: expected a list of tables", path=name)
        params = tuple(_parameter(p, f"{where}.parameters[{i}]", name) for i, p in enumerate(params_raw))
        if not emit and not hand:
            raise DataFileError(f"{where}: emits nothing; give 'emit' or 'by_handedness'", path=name)
        out[g] = GestureTokens(emit, hand, params)
    return Vocabulary(out, card, name)


def load_vocabulary(path: str | Path) -> Vocabulary:
    """Read a vocabulary TOML file. Raises :class:`DataFileError` naming the file and reason."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise SourceError(f"{p}: cannot read ({exc.strerror or exc})") from exc
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DataFileError(f"not valid TOML ({exc})", path=str(p)) from None
    return parse_vocabulary(data, str(p))


_DEFAULT: Vocabulary | None = None


def default_vocabulary() -> Vocabulary:
    """The shipped ``gestures/vocabulary.toml``."""
    global _DEFAULT
    if _DEFAULT is None:
        from robochat._resources import shared_file

        _DEFAULT = load_vocabulary(shared_file("gestures", "vocabulary.toml"))
    return _DEFAULT
