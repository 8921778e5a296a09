"""The backend options shared by ``run``, ``watch``, ``replay`` and ``demo``.

``--backend SPEC`` (see :mod:`robochat.backends.loader`), ``--connect URL`` and repeated
``--backend-option key=value``; the profile's ``[backend.<name>]`` table gives defaults.
"""

from __future__ import annotations

import argparse
from typing import Any

from robochat.backends.loader import BackendSpecError, load_backend, parse_option
from robochat.language.profile import Profile

__all__ = ["add_backend_arguments", "backend_from_args", "close_backend", "open_backend"]


def add_backend_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--backend``, ``--connect`` and ``--backend-option`` to a subcommand."""
    p.add_argument(
        "--backend", default="sim", metavar="SPEC",
        help="robot backend: sim (default), mavlink (ArduSub, e.g. a BlueROV2), an installed backend's name, "
             "path/to/file.py:Class, or an installed module:Class",
    )  # fmt: skip
    p.add_argument(
        "--connect", metavar="URL",
        help="where the robot is, for backends that connect (mavlink: tcp:127.0.0.1:5760, udpin:0.0.0.0:14550, "
             "/dev/ttyACM0,115200)",
    )  # fmt: skip
    p.add_argument(
        "--backend-option", action="append", default=[], metavar="KEY=VALUE",
        help="a backend setting (repeatable), e.g. allow_any_type=1; overrides the profile's [backend.NAME] table",
    )  # fmt: skip


def backend_from_args(args: argparse.Namespace, profile: Profile | None = None, **kwargs: Any) -> Any:
    """The backend the options name (not connected yet). ``kwargs`` go to its constructor."""
    options: dict[str, str] = {}
    for text in getattr(args, "backend_option", None) or ():
        key, value = parse_option(text)
        if key in options:
            raise BackendSpecError(f"--backend-option {key} given twice")
        options[key] = value
    return load_backend(args.backend, options=options, connect=getattr(args, "connect", None), profile=profile,
                        **kwargs)  # fmt: skip


def _early(backend: Any) -> bool:
    # Only a backend that says its connect() and close() may be called again (ours do) is
    # opened here: the session calls them once more, and a user's backend may not expect that.
    return bool(getattr(backend, "idempotent_connect", False))


def open_backend(args: argparse.Namespace, profile: Profile | None = None, **kwargs: Any) -> Any:
    """:func:`backend_from_args`, then ``connect()`` at once when the backend allows it, so
    that an unreachable robot is reported before any video is read."""
    backend = backend_from_args(args, profile, **kwargs)
    if _early(backend):
        try:
            backend.connect()
        except BaseException:
            backend.close()
            raise
    return backend


def close_backend(backend: Any) -> None:
    """Close a backend that :func:`open_backend` connected (the session may have closed it already)."""
    if _early(backend):
        backend.close()
