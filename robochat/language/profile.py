"""Robot profiles: the vocabulary of the language as data (TOML).

A profile names the parameters (unit, default, allowed range), the actions (which parameters
each reads, and what motion the simulator gives it), the language limits and the safety
envelope. The grammar knows only token *classes*; the profile fills them.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache, cached_property
from pathlib import Path
from typing import Any

from robochat._resources import data_file
from robochat.errors import DataFileError
from robochat.fileio import read_text
from robochat.language._profile_values import backend_tables as _backend_tables
from robochat.language._profile_values import limit as _limit
from robochat.language._profile_values import num as _num
from robochat.language._profile_values import table as _table
from robochat.language._profile_values import text as _text
from robochat.language._profile_values import word as _word

__all__ = [
    "ACTION_MOTIONS",
    "KEYWORDS",
    "ActionSpec",
    "Dynamics",
    "Envelope",
    "Limits",
    "OUT_OF_BAND",
    "EDITING",
    "ParamSpec",
    "Profile",
    "SHIPPED_PROFILES",
    "default_profile",
    "load_profile",
    "resolve_profile",
    "shipped_profile",
]

#: Structural words of the grammar (not from the profile).
KEYWORDS = ("POINT", "REPEAT", "MACRO", "RUN", "END", "EXECUTE", "RESET")
#: Editing tokens: only the live composer applies them.
EDITING = ("DELETE", "CLEAR")
#: Never part of a program: the interpreter's emergency-stop channel (ESTOP, RESUME) and the
#: diver's answer to a program read back before it runs (OK; ``watch --confirm``).
OUT_OF_BAND = ("ESTOP", "RESUME", "OK")
ACTION_MOTIONS = (
    "forward", "backward", "turn_left", "turn_right", "ascend", "descend",
    "goto_depth", "hover", "surface", "stop", "none",
)  # fmt: skip

_RESERVED = set(KEYWORDS) | set(EDITING) | set(OUT_OF_BAND)


@dataclass(frozen=True)
class ParamSpec:
    name: str
    unit: str
    default: float
    min: float
    max: float


@dataclass(frozen=True)
class ActionSpec:
    name: str
    reads: tuple[str, ...]
    motion: str = "none"
    description: str = ""


@dataclass(frozen=True)
class Limits:
    max_repeat: int = 100


@dataclass(frozen=True)
class Envelope:
    max_depth: float = 40.0
    max_speed: float = 1.5
    max_mission_time: float = 3600.0
    max_actions: int = 1_000_000
    max_nesting: int = 8
    vertical_speed: float = 0.3
    turn_rate: float = 30.0


@dataclass(frozen=True)
class Dynamics:
    """How the vehicle really moves, for a planner that tells the truth (``[dynamics]``).

    A profile without it plans every motion as SPEED x DURATION, at once at full speed (the
    simulator's model). With it, moves speed up against drag and end with the vehicle brought to
    rest on its end point, turns run at the vehicle's turn rate, and depth changes settle; see
    :mod:`robochat.interpreter.dynamics` for the equations. Units: m, s, deg.
    """

    #: Fastest forward/backward SPEED (m/s) the vehicle reaches.
    top_speed: float
    #: Fastest ascend/descend SPEED (m/s).
    vertical_top_speed: float
    #: m: the quadratic-drag length (mass / drag coefficient); sets the spin-up and coasting.
    drag_length: float
    #: 1/s: the linear drag, which brings coasting to an end.
    linear_drag: float
    #: s, after a move's distance is covered, to bring the vehicle to rest on its end point.
    move_settle: float
    #: m the vehicle stops short of a move's commanded end point (at most half the move).
    move_shortfall: float
    #: deg/s the vehicle turns at, whatever a turn's DURATION (a longer DURATION is waited out).
    turn_rate: float
    #: s lost reaching the turn rate.
    turn_lag: float
    #: s for the yaw rate to die out after a turn.
    turn_settle: float
    #: s for a depth change to settle once its target is reached.
    depth_settle: float
    #: m/s of a SURFACE (the vehicle's own surface mode).
    surface_speed: float
    #: A SPEED beyond the top speed: "refuse" (check fails at the token) or "clamp" (moved at
    #: the top speed over the same distance, taking longer, with a warning).
    over_limit: str = "refuse"


@dataclass(frozen=True)
class Profile:
    """A robot's vocabulary, limits and safety envelope."""

    name: str
    parameters: Mapping[str, ParamSpec]
    actions: Mapping[str, ActionSpec]
    limits: Limits = field(default_factory=Limits)
    envelope: Envelope = field(default_factory=Envelope)
    description: str = ""
    path: str | None = None
    #: ``[backend.<name>]`` tables: settings of a backend (the backend validates each value).
    backends: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    #: ``[dynamics]``: how the vehicle really moves; None plans SPEED x DURATION (the simulator's model).
    dynamics: Dynamics | None = None
    #: ``[profile] confirm``: seconds a live session reads each program back and waits for the
    #: diver's EXECUTE or OK before it runs (``watch --confirm``); None: programs run at once.
    confirm: float | None = None

    #: Every parameter at its default value, worked out once (the planner reads it for every
    #: program; :meth:`defaults` gives a copy).
    default_values: Mapping[str, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "default_values", {p.name: p.default for p in self.parameters.values()})

    def defaults(self) -> dict[str, float]:
        """Every parameter at its default value."""
        return dict(self.default_values)

    def words(self) -> dict[str, str]:
        """Map each word of the vocabulary to its token class (grammar terminal)."""
        return dict(self._words)

    @cached_property
    def _words(self) -> dict[str, str]:
        out = {k: k for k in KEYWORDS}
        out.update({k: k for k in EDITING})
        out.update({k: k for k in OUT_OF_BAND})
        out.update({p: "PARAM" for p in self.parameters})
        out.update({a: "ACTION" for a in self.actions})
        return out

    @cached_property
    def _vocabulary(self) -> tuple[str, ...]:
        return (
            tuple(str(d) for d in range(10))
            + KEYWORDS
            + tuple(self.parameters)
            + tuple(self.actions)
            + EDITING
            + OUT_OF_BAND
        )

    def vocabulary(self) -> tuple[str, ...]:
        """Every card word a diver can show, digits first."""
        return self._vocabulary

    def kind(self, word: str) -> str | None:
        """The token class of an upper-case word, or None when it is not in the vocabulary."""
        if len(word) == 1 and "0" <= word <= "9":  # ASCII digits only
            return "DIGIT"
        return self._words.get(word)


#: What each [envelope] value must be: (integer?, lowest allowed, lowest excluded?). A NaN or a
#: zero speed would switch a check off (every comparison with NaN is false) or plan a 10 m
#: dive in no time; ``max_nesting`` is capped because the checks walk blocks recursively.
_ENVELOPE_RULES: dict[str, tuple[bool, float, bool, float]] = {
    "max_depth": (False, 0.0, True, math.inf),
    "max_speed": (False, 0.0, True, math.inf),
    "max_mission_time": (False, 0.0, True, math.inf),
    "max_actions": (True, 1, False, 100_000_000),
    "max_nesting": (True, 1, False, 100),
    "vertical_speed": (False, 0.0, True, math.inf),
    "turn_rate": (False, 0.0, True, math.inf),
}
#: Parameters whose meaning in the motions forbids negative values.
_NON_NEGATIVE = ("DURATION", "SPEED", "DEPTH")


#: Each [dynamics] number: (lowest, lowest excluded?, highest). All are required.
_DYNAMICS_RULES: dict[str, tuple[float, bool, float]] = {
    "top_speed": (0.0, True, 100.0),
    "vertical_top_speed": (0.0, True, 100.0),
    "drag_length": (0.0, True, 1000.0),
    "linear_drag": (0.0, True, 100.0),
    "move_settle": (0.0, False, 600.0),
    "move_shortfall": (0.0, False, 100.0),
    "turn_rate": (0.0, True, 3600.0),
    "turn_lag": (0.0, False, 600.0),
    "turn_settle": (0.0, False, 600.0),
    "depth_settle": (0.0, False, 600.0),
    "surface_speed": (0.0, True, 100.0),
}
_OVER_LIMIT = ("refuse", "clamp")


def _dynamics(data: Mapping[str, Any], path: str) -> Dynamics | None:
    if "dynamics" not in data:
        return None
    table = _table(data, "dynamics", path)
    unknown = set(table) - set(_DYNAMICS_RULES) - {"over_limit"}
    if unknown:
        known = ", ".join([*_DYNAMICS_RULES, "over_limit"])
        raise DataFileError(f"[dynamics]: unknown keys {', '.join(sorted(unknown))}; known: {known}", path=path)
    missing = [k for k in _DYNAMICS_RULES if k not in table]
    if missing:
        raise DataFileError(f"[dynamics]: missing {', '.join(missing)} (all are needed)", path=path)
    values = {
        k: float(_limit(table[k], f"dynamics.{k}", (False, low, open_low, high), path))
        for k, (low, open_low, high) in _DYNAMICS_RULES.items()
    }
    over = _text(table, "over_limit", "dynamics", path, "refuse")
    if over not in _OVER_LIMIT:
        raise DataFileError(f"dynamics.over_limit must be one of {', '.join(_OVER_LIMIT)}, got {over!r}", path=path)
    return Dynamics(**values, over_limit=over)


def _from_dict(data: Mapping[str, Any], path: str) -> Profile:
    head = _table(data, "profile", path)
    params: dict[str, ParamSpec] = {}
    for name, spec in _table(data, "parameters", path).items():
        where = f"parameters.{name}"
        _word(name, where, "parameter", path)
        if name in _RESERVED:
            raise DataFileError(f"{where}: {name} is a reserved word of the language", path=path)
        if not isinstance(spec, dict):
            raise DataFileError(
                f"{where} must be a table ([{where}]) with default, min and max, got {spec!r}", path=path
            )
        lo, hi = _num(spec, "min", where, path), _num(spec, "max", where, path)
        default = _num(spec, "default", where, path)
        if not lo <= default <= hi:
            raise DataFileError(f"{where}: default {default:g} is outside [{lo:g}, {hi:g}]", path=path)
        if name in _NON_NEGATIVE and lo < 0:
            raise DataFileError(
                f"{where}.min must be at least 0 (a negative {name} means nothing), got {lo:g}", path=path
            )
        params[name] = ParamSpec(name, _text(spec, "unit", where, path), default, lo, hi)
    if not params:
        raise DataFileError("no [parameters.*] tables: a profile needs at least one parameter", path=path)
    actions: dict[str, ActionSpec] = {}
    for name, spec in _table(data, "actions", path).items():
        where = f"actions.{name}"
        _word(name, where, "action", path)
        if name in _RESERVED or name in params:
            raise DataFileError(f"{where}: {name} is already a word of the language", path=path)
        if not isinstance(spec, dict):
            raise DataFileError(f"{where} must be a table ([{where}]) with reads and motion, got {spec!r}", path=path)
        reads_value = spec.get("reads", [])
        if not isinstance(reads_value, list) or not all(isinstance(r, str) for r in reads_value):
            raise DataFileError(f"{where}.reads must be a list of parameter names, got {reads_value!r}", path=path)
        reads = tuple(reads_value)
        for r in reads:
            if r not in params:
                raise DataFileError(f"{where}.reads: unknown parameter {r!r}; known: {', '.join(params)}", path=path)
        motion = _text(spec, "motion", where, path, "none")
        if motion not in ACTION_MOTIONS:
            raise DataFileError(
                f"{where}.motion: unknown motion {motion!r}; expected one of {', '.join(ACTION_MOTIONS)}", path=path
            )
        actions[name] = ActionSpec(name, reads, motion, _text(spec, "description", where, path))
    if not actions:
        raise DataFileError("no [actions.*] tables: a profile needs at least one action", path=path)
    lim = _table(data, "limits", path)
    env = _table(data, "envelope", path)
    unknown = set(env) - set(Envelope.__dataclass_fields__)
    if unknown:
        raise DataFileError(f"[envelope]: unknown keys {', '.join(sorted(unknown))}", path=path)
    unknown = set(lim) - set(Limits.__dataclass_fields__)
    if unknown:
        raise DataFileError(f"[limits]: unknown keys {', '.join(sorted(unknown))}", path=path)
    limits = Limits(
        max_repeat=int(
            _limit(lim.get("max_repeat", Limits.max_repeat), "limits.max_repeat", (True, 0, False, 10**9), path)
        )
    )
    envelope = Envelope(**{k: _limit(v, f"envelope.{k}", _ENVELOPE_RULES[k], path) for k, v in env.items()})  # type: ignore[arg-type]
    return Profile(
        name=_text(head, "name", "profile", path, Path(path).stem),
        parameters=params,
        actions=actions,
        limits=limits,
        envelope=envelope,
        description=_text(head, "description", "profile", path),
        path=path,
        backends=_backend_tables(data.get("backend", {}), path),
        dynamics=_dynamics(data, path),
        confirm=_confirm(head, path),
    )


def _confirm(head: Mapping[str, Any], path: str) -> float | None:
    value = head.get("confirm")
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not (math.isfinite(value) and value > 0):
        raise DataFileError(f"profile.confirm must be a number of seconds > 0, got {value!r}", path=path)
    return float(value)


def load_profile(path: str | Path) -> Profile:
    """Read a profile TOML file; errors name the file (and the line for TOML syntax)."""
    p = Path(path)
    text = read_text(p, "the profile")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(f"invalid TOML: {exc}", path=str(p)) from None
    return _from_dict(data, str(p))


#: Profiles shipped in the package, by name (``--profile NAME``): file names in ``robochat/data``.
SHIPPED_PROFILES: Mapping[str, str] = {"aqua-sim": "profile.toml", "bluerov2": "bluerov2.toml"}


@cache
def default_profile() -> Profile:
    """The profile shipped in the package (``robochat/data/profile.toml``), loaded once."""
    return load_profile(data_file("profile.toml"))


@cache
def shipped_profile(name: str) -> Profile:
    """A profile shipped in the package by name (see :data:`SHIPPED_PROFILES`), loaded once."""
    file = SHIPPED_PROFILES.get(name)
    if file is None:
        raise DataFileError(f"no shipped profile {name!r}; shipped: {', '.join(SHIPPED_PROFILES)}", path=name)
    return default_profile() if name == "aqua-sim" else load_profile(data_file(file))


def resolve_profile(spec: str) -> Profile:
    """``--profile``: a shipped profile's name (``bluerov2``) unless a file of that name exists,
    otherwise a TOML file's path."""
    if spec in SHIPPED_PROFILES and not Path(spec).is_file():
        return shipped_profile(spec)
    return load_profile(spec)
