"""`robochat warmup`: compile the gesture kernels now, not during the first gesture of a dive."""

from __future__ import annotations

import argparse
import json

from robochat.cli._values import positive

__all__ = ["register"]


def _cmd_warmup(args: argparse.Namespace) -> int:
    from robochat.gestures.matching import jit

    if not args.json:
        print("compiling the gesture kernels (numba; 10-20 s after an install, then cached) ...", flush=True)
    report = jit.warm_up(timeout=args.timeout)
    if args.json:
        print(json.dumps(report.to_json()))
    else:
        print(report.describe())
    # Without numba there is nothing to compile: the numpy code serves, and that is fine.
    return 1 if report.numba is not None and report.state != "ready" else 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``robochat warmup``."""
    p = sub.add_parser("warmup", help="compile the gesture kernels now (numba), and say how long it took")
    p.add_argument(
        "--timeout", type=positive("seconds"), default=None, metavar="S", help="give up waiting after S seconds"
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_warmup)
