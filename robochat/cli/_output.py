"""What the subcommands share: reading a program (``-`` is stdin), JSON output, error objects.

JSON conventions (those of ``markers --json`` and ``gestures eval --json``): one JSON document
on stdout, and nothing else there; keys in snake_case; seconds, metres and degrees as in the
trace; a command over several files prints one object per file, a list when there are several.
Exit codes do not change with ``--json``.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from robochat.errors import (
    DataFileError,
    EnvelopeError,
    ExecutionError,
    PositionalError,
    RoboChatError,
    SourceError,
)
from robochat.fileio import read_text

__all__ = [
    "EXIT_INPUT", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_USAGE", "STDIN", "error_json", "exit_code", "print_json",
    "read_program", "report", "shown_name",
]  # fmt: skip

EXIT_OK = 0
EXIT_INPUT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell's convention; docs/mavlink.md, "Exit codes"

#: The file name that means standard input.
STDIN = "-"
_STDIN_NAME = "<stdin>"


def shown_name(path: str) -> str:
    """How a file is named in messages (``<stdin>`` for ``-``)."""
    return _STDIN_NAME if path == STDIN else path


def read_program(path: str) -> str:
    """The text of a program file, or of standard input for ``-``."""
    if path != STDIN:
        return read_text(path, "the program")
    try:
        return sys.stdin.read()
    except UnicodeDecodeError as exc:
        raise DataFileError(f"the program is not UTF-8 text (byte {exc.start})", path=_STDIN_NAME) from None
    except OSError as exc:
        raise SourceError(f"{_STDIN_NAME}: cannot read the program ({exc})") from exc


def report(err: RoboChatError) -> None:
    """Print an error the way every subcommand does."""
    text = err.describe() if isinstance(err, PositionalError) else str(err)
    print(f"error: {text}", file=sys.stderr)


def exit_code(err: RoboChatError) -> int:
    """The exit code of an error, as :func:`robochat.cli.main` maps it: 2 for I/O, else 1."""
    return 2 if isinstance(err, SourceError) else 1


def error_json(err: RoboChatError) -> dict[str, Any]:
    """An error as a JSON object: ``kind`` and ``message``, and the position when it has one."""
    if isinstance(err, PositionalError):
        kind = "envelope" if isinstance(err, EnvelopeError) else type(err).__name__.removeprefix("RoboChat")
        out: dict[str, Any] = {
            "kind": kind.removesuffix("Error").lower(),
            "message": err.message,
            "file": err.filename,
            "line": err.line,
            "column": err.column,
            "index": err.index,
            "token": err.token,
            "expected": list(err.expected),
        }
        if isinstance(err, EnvelopeError):
            out["limit"], out["value"] = err.limit, err.value
        return out
    kinds = ((SourceError, "source"), (DataFileError, "data"), (ExecutionError, "execution"))
    kind = next((name for cls, name in kinds if isinstance(err, cls)), "input")
    return {"kind": kind, "message": str(err)}


def print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=1))
