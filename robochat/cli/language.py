"""``robochat check``, ``robochat fmt`` and ``robochat tokens``."""

from __future__ import annotations

import argparse

from robochat.errors import InputError, PositionalError
from robochat.fileio import read_text
from robochat.language import check_script, default_profile, load_profile, parse, render_pretty, render_text
from robochat.language.profile import Profile

__all__ = ["add_profile_option", "profile_from_args", "register"]


def add_profile_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", metavar="PROFILE.toml", help="robot profile (default: the shipped one)")


def profile_from_args(args: argparse.Namespace) -> Profile:
    path = getattr(args, "profile", None)
    return load_profile(path) if path else default_profile()


def _check(args: argparse.Namespace) -> int:
    profile = profile_from_args(args)
    texts = {f: read_text(f, "the program") for f in args.files}  # a missing file is a usage error: exit 2
    failed = 0
    for name, text in texts.items():
        try:
            script = parse(text, profile=profile, filename=name)
            check_script(script, profile=profile, source=text, filename=name)
        except PositionalError as err:
            failed += 1
            print(err.describe())
            if err.expected:
                print(f"  expected: {', '.join(err.expected)}")
            continue
        except InputError as err:
            failed += 1
            print(f"{name}: {err}")
            continue
        n = len(script.programs)
        print(f"{name}: ok ({n} program{'s' if n != 1 else ''})")
    return 1 if failed else 0


def _fmt(args: argparse.Namespace) -> int:
    profile = profile_from_args(args)
    text = read_text(args.file, "the program")
    script = parse(text, profile=profile, filename=args.file)
    check_script(script, profile=profile, source=text, filename=args.file)
    if args.oneline:
        print(render_text(script))
    else:
        print(render_pretty(script), end="")
    return 0


def _tokens(args: argparse.Namespace) -> int:
    profile = profile_from_args(args)
    print(f"profile {profile.name}" + (f" ({profile.path})" if profile.path else ""))
    print("digits:     0 1 2 3 4 5 6 7 8 9, POINT (decimal point)")
    print("parameters:")
    for spec in profile.parameters.values():
        print(f"  {spec.name:<14} {spec.unit:<5} default {spec.default:g}, range {spec.min:g} to {spec.max:g}")
    print("actions:")
    for a in profile.actions.values():
        reads = ", ".join(a.reads) if a.reads else "no parameters"
        print(f"  {a.name:<14} reads {reads}")
    print("blocks:     <n> REPEAT ... END, <n> MACRO ... END, <n> RUN, RESET, EXECUTE")
    print(f"limits:     REPEAT count at most {profile.limits.max_repeat}")
    print("editing:    DELETE (undo the last token), CLEAR (discard the unfinished program)")
    print("out of band: ESTOP (emergency stop, latches), RESUME (release the latch)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("check", help="check RoboChat files; prints ok or the errors")
    p.add_argument("files", nargs="+", metavar="FILE")
    add_profile_option(p)
    p.set_defaults(func=_check)
    p = sub.add_parser("fmt", help="print a file in canonical form")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--oneline", action="store_true", help="one line per file, like the paper's Fig. 1")
    add_profile_option(p)
    p.set_defaults(func=_fmt)
    p = sub.add_parser("tokens", help="list the vocabulary of the active profile")
    add_profile_option(p)
    p.set_defaults(func=_tokens)
