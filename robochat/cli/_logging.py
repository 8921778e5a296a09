"""The options every command takes: ``-v/--verbose``, ``-q/--quiet``, ``--log-file``.

They may come before or after the subcommand (``robochat -v run f.rc`` = ``robochat run f.rc
-v``). Only the CLI configures logging: it puts a handler on the ``robochat`` logger for the
time of one command and takes it off again; the library only logs (``logging.getLogger(__name__)``
under ``robochat``).

Levels on stderr: warnings and errors by default; ``-v`` adds info, ``-vv`` debug; ``-q``
shows errors only, and also quiets the commands' own output where they have a quiet mode
(run, watch, replay, demo print only their summary) and the progress bars. ``--log-file F``
appends info and above (debug with ``-vv``) to F, whatever ``-q`` says.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager

from robochat.errors import SourceError

__all__ = ["add_global_options", "add_global_options_everywhere", "add_quiet_option", "logging_for", "show_progress"]

LOGGER = "robochat"
_STDERR_FORMAT = "%(levelname)s %(name)s: %(message)s"
_FILE_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def add_global_options(parser: argparse.ArgumentParser, *, suppress: bool = False) -> None:
    """Add the global options; ``suppress`` (on subcommands) keeps a value given before the
    subcommand instead of resetting it to the default."""

    def default(value: object) -> object:
        return argparse.SUPPRESS if suppress else value

    group = parser.add_argument_group("output and logging (before or after the command)")
    group.add_argument("-v", "--verbose", action="count", default=default(0),
                       help="log more on stderr: -v info, -vv debug")  # fmt: skip
    if "--quiet" not in parser._option_string_actions:  # run, watch ... define their own --quiet
        group.add_argument("-q", "--quiet", action="store_true", default=default(False),
                           help="print errors only: no warnings, no progress bars")  # fmt: skip
    group.add_argument("--log-file", metavar="FILE", default=default(None),
                       help="append the log (info and above; debug with -vv) to FILE")  # fmt: skip


def add_quiet_option(parser: argparse.ArgumentParser, help: str) -> None:
    """A command's own ``-q/--quiet`` (what it leaves out), which is also the global one."""
    parser.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help=f"{help}; errors only")


def _subparsers(parser: argparse.ArgumentParser) -> Iterator[argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):  # aliases share one parser
                yield sub
                yield from _subparsers(sub)


def add_global_options_everywhere(parser: argparse.ArgumentParser) -> None:
    """The global options on ``parser`` and on every (nested) subcommand."""
    add_global_options(parser)
    for sub in _subparsers(parser):
        add_global_options(sub, suppress=True)


def show_progress(args: argparse.Namespace) -> bool | None:
    """Whether to draw progress bars: ``--progress/--no-progress`` when the command has it,
    never with ``-q``, else None (only on a terminal)."""
    chosen = getattr(args, "progress", None)
    if chosen is not None:
        return bool(chosen)
    return False if getattr(args, "quiet", False) else None


@contextmanager
def logging_for(args: argparse.Namespace) -> Iterator[None]:
    """Log to stderr (and ``--log-file``) as the options say, for the time of one command."""
    verbose = int(getattr(args, "verbose", 0) or 0)
    quiet = bool(getattr(args, "quiet", False))
    console_level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logger = logging.getLogger(LOGGER)
    handlers: list[logging.Handler] = []
    console = logging.StreamHandler(sys.stderr)
    console.setLevel(console_level)
    console.setFormatter(logging.Formatter(_STDERR_FORMAT))
    handlers.append(console)
    levels = [console_level]
    path = getattr(args, "log_file", None)
    if path:
        try:
            file = logging.FileHandler(path, mode="a", encoding="utf-8")
        except OSError as exc:
            raise SourceError(f"{path}: cannot open the log file ({exc.strerror or exc})") from exc
        file_level = logging.DEBUG if verbose >= 2 else logging.INFO
        file.setLevel(file_level)
        file.setFormatter(logging.Formatter(_FILE_FORMAT))
        handlers.append(file)
        levels.append(file_level)
    previous = logger.level
    logger.setLevel(min(levels))
    for h in handlers:
        logger.addHandler(h)
    try:
        yield
    finally:
        for h in handlers:
            logger.removeHandler(h)
            h.close()
        logger.setLevel(previous)
