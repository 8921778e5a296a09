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

__all__ = [
    "ACTION_MOTIONS",
    "KEYWORDS",
    "ActionSpec",
    "Envelope",
    "Limits",
    "OUT_OF_BAND",
    "EDITING",
    "ParamSpec",
    "Profile",
    "default_profile",
    "load_profile",
]

#: Structural words of the grammar (not from the profile).
KEYWORDS = ("POINT", "REPEAT", "MACRO", "RUN", "END", "EXECUTE", "RESET")
#: Editing tokens: only the live composer applies them.
EDITING = ("DELETE", "CLEAR")
#: Never part of a program: the interpreter's emergency-stop channel.
OUT_OF_BAND = ("ESTOP", "RESUME")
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

    def defaults(self) -> dict[str, float]:
        """Every parameter at its default value."""
        return {p.name: p.default for p in self.parameters.values()}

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


def _num(table: Mapping[str, Any], key: str, where: str, path: str, default: float | None = None) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise DataFileError(f"{where}.{key} must be a finite number, got {value!r}", path=path)
    return float(value)


def _option_value(value: Any) -> bool:
    """A backend setting: a string, a finite number, a boolean, or an array of them."""
    if isinstance(value, list):
        return all(_option_value(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return isinstance(value, str | int | bool)


def _backend_tables(data: Any, path: str) -> dict[str, dict[str, Any]]:
    if not isinstance(data, dict):
        raise DataFileError("backend must be a table of [backend.<name>] tables", path=path)
    out: dict[str, dict[str, Any]] = {}
    for name, table in data.items():
        if not isinstance(table, dict):
            raise DataFileError(f"backend.{name} must be a table ([backend.{name}])", path=path)
        for key, value in table.items():
            if not _option_value(value):
                raise DataFileError(
                    f"backend.{name}.{key}: expected a string, a finite number, a boolean or an array of them, "
                    f"got {value!r}",
                    path=path,
                )
        out[name] = dict(table)
    return out


def _from_dict(data: Mapping[str, Any], path: str) -> Profile:
    head = data.get("profile", {})
    params: dict[str, ParamSpec] = {}
    for name, spec in dict(data.get("parameters", {})).items():
        where = f"parameters.{name}"
        if not name.isidentifier() or name.upper() != name:
            raise DataFileError(f"{where}: parameter names are upper-case words", path=path)
        if name in _RESERVED:
            raise DataFileError(f"{where}: {name} is a reserved word of the language", path=path)
        lo, hi = _num(spec, "min", where, path), _num(spec, "max", where, path)
        default = _num(spec, "default", where, path)
        if not lo <= default <= hi:
            raise DataFileError(f"{where}: default {default:g} is outside [{lo:g}, {hi:g}]", path=path)
        params[name] = ParamSpec(name, str(spec.get("unit", "")), default, lo, hi)
    if not params:
        raise DataFileError("no [parameters.*] tables: a profile needs at least one parameter", path=path)
    actions: dict[str, ActionSpec] = {}
    for name, spec in dict(data.get("actions", {})).items():
        where = f"actions.{name}"
        if not name.isidentifier() or name.upper() != name:
            raise DataFileError(f"{where}: action names are upper-case words", path=path)
        if name in _RESERVED or name in params:
            raise DataFileError(f"{where}: {name} is already a word of the language", path=path)
        reads = tuple(spec.get("reads", ()))
        for r in reads:
            if r not in params:
                raise DataFileError(f"{where}.reads: unknown parameter {r!r}; known: {', '.join(params)}", path=path)
        motion = str(spec.get("motion", "none"))
        if motion not in ACTION_MOTIONS:
            raise DataFileError(
                f"{where}.motion: unknown motion {motion!r}; expected one of {', '.join(ACTION_MOTIONS)}", path=path
            )
        actions[name] = ActionSpec(name, reads, motion, str(spec.get("description", "")))
    if not actions:
        raise DataFileError("no [actions.*] tables: a profile needs at least one action", path=path)
    lim = dict(data.get("limits", {}))
    env = dict(data.get("envelope", {}))
    base_env = Envelope()
    try:
        limits = Limits(max_repeat=int(lim.get("max_repeat", Limits.max_repeat)))
        envelope = Envelope(**{k: type(getattr(base_env, k))(v) for k, v in env.items() if hasattr(base_env, k)})
    except (TypeError, ValueError) as exc:
        raise DataFileError(f"[limits] or [envelope]: {exc}", path=path) from None
    unknown = set(env) - set(Envelope.__dataclass_fields__)
    if unknown:
        raise DataFileError(f"[envelope]: unknown keys {', '.join(sorted(unknown))}", path=path)
    return Profile(
        name=str(head.get("name", Path(path).stem)),
        parameters=params,
        actions=actions,
        limits=limits,
        envelope=envelope,
        description=str(head.get("description", "")),
        path=path,
        backends=_backend_tables(data.get("backend", {}), path),
    )


def load_profile(path: str | Path) -> Profile:
    """Read a profile TOML file; errors name the file (and the line for TOML syntax)."""
    p = Path(path)
    text = read_text(p, "the profile")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(f"invalid TOML: {exc}", path=str(p)) from None
    return _from_dict(data, str(p))


@cache
def default_profile() -> Profile:
    """The profile shipped in the package (``robochat/data/profile.toml``), loaded once."""
    return load_profile(data_file("profile.toml"))
