"""One root for every error RoboChat raises on purpose.

The tree (the CLI maps the branches to exit codes)::

    RoboChatError
    ├── InputError                  a user's input is wrong            -> exit 1
    │   ├── PositionalError         ... at a token of a program
    │   │   ├── RoboChatSyntaxError     the tokens do not form a program
    │   │   └── RoboChatSemanticError   well formed, but cannot mean anything
    │   │       └── EnvelopeError       the plan breaks the safety envelope
    │   └── DataFileError           a profile, deck, database, CSV, journal ... is wrong
    ├── ExecutionError              something failed while the robot moved -> exit 1
    │   └── EmergencyStopped        the e-stop cut the program short
    └── SourceError                 a file, folder or camera cannot be read -> exit 2
"""

import collections.abc as _abc

__all__ = [
    "DataFileError",
    "EmergencyStopped",
    "EnvelopeError",
    "ExecutionError",
    "InputError",
    "PositionalError",
    "RoboChatError",
    "RoboChatSemanticError",
    "RoboChatSyntaxError",
    "SourceError",
]


class RoboChatError(Exception):
    """Root of every error RoboChat raises on purpose."""


class InputError(RoboChatError):
    """The user's input (a program, a file) is wrong; fixing the input fixes it."""


class PositionalError(InputError):
    """An error located at one token of a program.

    ``line`` and ``column`` are 1-based and set for text input; ``index`` is the 0-based
    position of the token in the token stream and is always set (-1 at end of input is
    expressed as ``index == len(tokens)``). ``expected`` holds the canonical token names or
    classes that would have been acceptable (empty when not meaningful).
    """

    def __init__(
        self,
        message: str,
        *,
        token: str | None = None,
        index: int = 0,
        line: int | None = None,
        column: int | None = None,
        expected: _abc.Iterable[str] = (),
        source: str | None = None,
        tokens: _abc.Sequence[str] | None = None,
        filename: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.token = token
        self.index = index
        self.line = line
        self.column = column
        self.expected = tuple(sorted(set(expected)))
        self.source = source
        self.tokens = tuple(tokens) if tokens is not None else None
        self.filename = filename

    def where(self) -> str:
        """``file:line:column`` for text, ``token N`` for a token stream."""
        prefix = f"{self.filename}:" if self.filename else ""
        if self.line is not None and self.column is not None:
            return f"{prefix}{self.line}:{self.column}"
        return f"{prefix}token {self.index + 1}"

    def context(self) -> str:
        """The offending source line (or token stream) with a caret under the token."""
        if self.source is not None and self.line is not None and self.column is not None:
            lines = self.source.splitlines() or [""]
            text = lines[self.line - 1] if 0 < self.line <= len(lines) else ""
            width = max(1, len(self.token or "")) if self.token else 1
            return f"{text}\n{' ' * (self.column - 1)}{'^' * width}"
        if self.tokens is not None:
            words = list(self.tokens)
            offset = sum(len(w) + 1 for w in words[: self.index])
            width = len(words[self.index]) if self.index < len(words) else 1
            return f"{' '.join(words)}\n{' ' * offset}{'^' * width}"
        return ""

    def __str__(self) -> str:
        return f"{self.where()}: {self.message}"

    def describe(self) -> str:
        """The full report: position, message, context with caret."""
        ctx = self.context()
        return f"{self}\n{ctx}" if ctx else str(self)

    def with_file(self, filename: str) -> "PositionalError":
        self.filename = filename
        return self


class RoboChatSyntaxError(PositionalError):
    """The tokens do not form a RoboChat program."""


class RoboChatSemanticError(PositionalError):
    """A well-formed program that cannot be run (unknown macro, recursion, out of range ...).

    ``finding``: the checker's structured finding (:class:`robochat.language.checker.Finding`:
    kind, token, position, facts) when a check rule raised it, else None.
    """

    finding: object | None = None


class EnvelopeError(RoboChatSemanticError):
    """The planned program would break the robot profile's safety envelope.

    ``limit`` names the envelope entry (e.g. ``max_depth``) and ``value`` the planned value.
    """

    def __init__(self, message: str, *, limit: str, value: float, **kw: object) -> None:
        super().__init__(message, **kw)  # type: ignore[arg-type]
        self.limit = limit
        self.value = value


class DataFileError(InputError):
    """A data file (profile, deck, gesture database, observation CSV, journal) is invalid."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None) -> None:
        where = path or ""
        if path and line is not None:
            where = f"{path}:{line}"
        super().__init__(f"{where}: {message}" if where else message)
        self.path = path
        self.line = line
        self.reason = message


class ExecutionError(RoboChatError):
    """Running a program failed after it started (a backend raised, for instance)."""


class EmergencyStopped(ExecutionError):
    """The emergency stop cut a program short, or refused to start one while latched."""


class SourceError(RoboChatError):
    """A file, folder, video or camera cannot be opened or read."""
