"""The ``robochat`` command: a thin layer over the library.

Each part registers its subcommands from its own module here (``language``, ``interpreter``,
``gestures``, ``vision``). A subcommand is a function ``(args) -> int``. Our error branches
map to exit codes: a user's error in their input is 1, a usage or I/O error is 2.

May import: everything; nothing imports the CLI.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from robochat import __version__
from robochat.cli._logging import add_global_options_everywhere, logging_for
from robochat.cli._output import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, report
from robochat.errors import ExecutionError, InputError, RoboChatError, SourceError

__all__ = ["EXIT_INPUT", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_USAGE", "main", "report"]


def _build_parser() -> argparse.ArgumentParser:
    from robochat.cli import gestures, interpreter, language, vision, warmup

    parser = argparse.ArgumentParser(
        prog="robochat", description="Program an underwater robot with marker cards and gestures."
    )
    parser.add_argument("--version", action="version", version=f"robochat {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in (language, interpreter, gestures, vision, warmup):
        module.register(sub)
    add_global_options_everywhere(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on usage errors, 0 on --help
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        with logging_for(args):
            return int(args.func(args))
    except SourceError as err:
        report(err)
        return EXIT_USAGE
    except (InputError, ExecutionError) as err:
        report(err)
        return EXIT_INPUT
    except RoboChatError as err:
        report(err)
        return EXIT_INPUT
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP outside a running program: exit 130
        print(f"interrupted ({exc or 'Ctrl-C'})", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
