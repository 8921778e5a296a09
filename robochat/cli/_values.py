"""Validated option values: argparse refuses a bad one as a usage error (exit 2) with a
message naming the option and what it expects, before anything runs."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["positive"]


def positive(what: str) -> Callable[[str], float]:
    """An argparse ``type``: a finite number above 0; ``what`` says what it counts."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number ({what}), got {text!r}") from None
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"expected a finite number above 0 ({what}), got {text!r}")
        return value

    parse.__name__ = "positive number"
    return parse
