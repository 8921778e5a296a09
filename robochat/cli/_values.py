"""Validated option values: argparse refuses a bad one as a usage error (exit 2) with a
message naming the option and what it expects, before anything runs."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable

from robochat.errors import SourceError

__all__ = ["distinct_outputs", "non_negative", "positive", "positive_int"]


def _number(what: str, ok: Callable[[float], bool], bound: str, name: str) -> Callable[[str], float]:
    """An argparse ``type``: a finite number for which ``ok`` holds; ``bound`` says which."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number ({what}), got {text!r}") from None
        if not math.isfinite(value) or not ok(value):
            raise argparse.ArgumentTypeError(f"expected a finite number {bound} ({what}), got {text!r}")
        return value

    parse.__name__ = name  # argparse names the type by it in its own messages
    return parse


def positive(what: str) -> Callable[[str], float]:
    """An argparse ``type``: a finite number above 0; ``what`` says what it counts."""
    return _number(what, lambda v: v > 0, "above 0", "positive number")


def non_negative(what: str) -> Callable[[str], float]:
    """An argparse ``type``: a finite number of at least 0; ``what`` says what it counts."""
    return _number(what, lambda v: v >= 0, "of at least 0", "number")


def positive_int(text: str) -> int:
    """An argparse ``type``: a whole number of at least 1 (a count)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 1")
    return value


def _key(path: str) -> tuple[int, int] | str:
    """What identifies a file: its device and inode when it exists (hard links, ``./x``),
    else its resolved path."""
    try:
        st = os.stat(path)
        return (st.st_dev, st.st_ino)
    except OSError:
        return os.path.realpath(path)


def _is_file_name(value: object) -> bool:
    # "-" is standard input; a camera index or a stream URL is not a file to protect
    return isinstance(value, str) and value not in ("", "-") and not value.isdigit() and "://" not in value


def distinct_outputs(inputs: dict[str, object], outputs: dict[str, object]) -> None:
    """Refuse (a usage error, before anything runs) an output option that names an input or
    another output: ``watch v.avi --journal v.avi`` would truncate the video."""
    seen: dict[tuple[int, int] | str, str] = {}
    for what, value in inputs.items():
        if not _is_file_name(value):
            continue
        if os.path.isdir(str(value)):  # a folder (images, samples): each file in it is an input
            seen.setdefault(_key(str(value)), what)
            kind = "an image" if "source" in what else "a file"  # a folder source holds images
            for top, _dirs, files in os.walk(str(value)):
                for name in files:
                    path = os.path.join(top, name)
                    if os.path.isfile(path):
                        seen.setdefault(_key(path), f"{kind} of {what} ({value})")
        else:
            seen.setdefault(_key(str(value)), what)
    for what, value in outputs.items():
        if not _is_file_name(value):
            continue
        key = _key(str(value))
        if key in seen:
            raise SourceError(f"{what} {value} is also {seen[key]}: it would be overwritten; name another file")
        seen[key] = what
