"""Read a user's text file with the project's errors: one place for what can go wrong.

A file that cannot be opened is a :class:`SourceError` (exit 2); a file that is not UTF-8 text
(an image passed as a program, say) is a :class:`DataFileError` naming it (exit 1).
"""

from __future__ import annotations

from pathlib import Path

from robochat.errors import DataFileError, SourceError

__all__ = ["read_text"]


def read_text(path: str | Path, what: str = "the file") -> str:
    """The text of ``path``; ``what`` names the file in the error ("the deck", "profile")."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SourceError(f"{p}: no such file") from None
    except OSError as exc:
        raise SourceError(f"{p}: cannot read {what} ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise DataFileError(f"{what} is not UTF-8 text (byte {exc.start})", path=str(p)) from None
