"""The values of a profile's TOML (:mod:`robochat.language.profile`) read and checked one by
one: numbers finite and within their rules, tables, strings, upper-case words, backend
settings. Every error is a :class:`~robochat.errors.DataFileError` naming the file and the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from robochat.errors import DataFileError
from robochat.fileio import finite_number

__all__ = ["backend_tables", "limit", "num", "option_value", "table", "text", "word"]


def num(table: Mapping[str, Any], key: str, where: str, path: str, default: float | None = None) -> float:
    """``table[key]`` (or ``default``) as a finite number; the error names ``where.key``."""
    value = table.get(key, default)
    if not finite_number(value):
        raise DataFileError(f"{where}.{key} must be a finite number, got {value!r}", path=path)
    return float(value)


def limit(value: Any, key: str, rule: tuple[bool, float, bool, float], path: str) -> float | int:
    """``value`` within ``rule`` (integer?, lowest, lowest excluded?, highest), or an error naming ``key``."""
    integer, low, open_low, high = rule
    kind = "a whole number" if integer else "a finite number"
    if not finite_number(value):
        raise DataFileError(f"{key} must be {kind}, got {value!r}", path=path)
    if integer and not float(value).is_integer():
        raise DataFileError(f"{key} must be {kind}, got {value!r}", path=path)
    if value < low or (open_low and value == low) or value > high:
        bound = f"above {low:g}" if open_low else f"at least {low:g}"
        if high != math.inf:
            bound += f" and at most {high:g}"
        raise DataFileError(f"{key} must be {bound}, got {value!r}", path=path)
    return int(value) if integer else float(value)


def table(data: Mapping[str, Any], key: str, path: str) -> dict[str, Any]:
    """The TOML table ``[key]`` (empty when absent)."""
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise DataFileError(f"{key} must be a table ([{key}]), got {value!r}", path=path)
    return value


def text(table: Mapping[str, Any], key: str, where: str, path: str, default: str = "") -> str:
    """``table[key]`` (or ``default``) as a string."""
    value = table.get(key, default)
    if not isinstance(value, str):
        raise DataFileError(f"{where}.{key} must be a string, got {value!r}", path=path)
    return value


def word(name: Any, where: str, what: str, path: str) -> None:
    """Refuse a ``what`` name that is not an upper-case ASCII word (a card's word)."""
    if not isinstance(name, str) or not name.isascii() or not name.isidentifier() or name.upper() != name:
        raise DataFileError(f"{where}: {what} names are upper-case ASCII words", path=path)


def option_value(value: Any) -> bool:
    """A backend setting: a string, a finite number, a boolean, or an array of them."""
    if isinstance(value, list):
        return all(option_value(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return isinstance(value, str | int | bool)


def backend_tables(data: Any, path: str) -> dict[str, dict[str, Any]]:
    """The ``[backend.<name>]`` tables, each value checked by :func:`option_value`."""
    if not isinstance(data, dict):
        raise DataFileError("backend must be a table of [backend.<name>] tables", path=path)
    out: dict[str, dict[str, Any]] = {}
    for name, table in data.items():
        if not isinstance(table, dict):
            raise DataFileError(f"backend.{name} must be a table ([backend.{name}])", path=path)
        for key, value in table.items():
            if not option_value(value):
                raise DataFileError(
                    f"backend.{name}.{key}: expected a string, a finite number, a boolean or an array of them, "
                    f"got {value!r}",
                    path=path,
                )
        out[name] = dict(table)
    return out
