"""`robochat` subcommands of the vision part (registered by :mod:`robochat.cli`)."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add this part's subcommands (none yet)."""
