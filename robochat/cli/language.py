"""``robochat check``, ``robochat fmt`` and ``robochat tokens``."""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict
from typing import Any

from robochat.cli._output import STDIN, error_json, exit_code, print_json, read_program, report, shown_name
from robochat.errors import PositionalError, RoboChatError
from robochat.fileio import write_text_atomic
from robochat.interpreter.script import plan_script
from robochat.language import default_profile, parse
from robochat.language.format import format_source
from robochat.language.profile import Profile, resolve_profile

__all__ = ["add_json_option", "add_profile_option", "profile_from_args", "register"]


def add_json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")


def add_profile_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", metavar="PROFILE",
                   help="robot profile: a TOML file, or shipped: aqua-sim (default), bluerov2")  # fmt: skip


def profile_from_args(args: argparse.Namespace) -> Profile:
    path = getattr(args, "profile", None)
    return resolve_profile(path) if path else default_profile()


def _check_one(path: str, profile: Profile) -> tuple[int, dict[str, Any], str]:
    """Check one file as ``run`` would (syntax, checks, the envelope): (exit code, JSON, text)."""
    name = shown_name(path)
    try:
        text = read_program(path)
        script = parse(text, profile=profile, filename=name)
        plans = plan_script(script, profile=profile, source=text, filename=name)
    except PositionalError as err:
        lines = err.describe() + (f"\n  expected: {', '.join(err.expected)}" if err.expected else "")
        return 1, {"file": name, "ok": False, "error": error_json(err)}, lines
    except RoboChatError as err:
        shown = str(err) if str(err).startswith(name) else f"{name}: {err}"
        return exit_code(err), {"file": name, "ok": False, "error": error_json(err)}, shown
    for warning in (w for p in plans for w in p.warnings):
        print(f"warning: {name}: {warning}", file=sys.stderr)
    n = len(plans)
    actions, duration = sum(len(p) for p in plans), sum(p.duration for p in plans)
    report = {"file": name, "ok": True, "programs": n, "actions": actions, "duration": duration}
    summary = f"{n} program{'s' if n != 1 else ''}, {actions} action{'s' if actions != 1 else ''}, {duration:.2f} s"
    return 0, report, f"{name}: ok ({summary})"


def _check(args: argparse.Namespace) -> int:
    """Every file is reported; the exit code is the worst: 2 (unreadable) over 1 (invalid)."""
    profile = profile_from_args(args)
    worst = 0
    reports = []
    for path in args.files:
        code, report, text = _check_one(path, profile)
        worst = max(worst, code)
        reports.append(report)
        if not args.json:
            print(f"error: {text}" if code == 2 else text, file=sys.stderr if code == 2 else sys.stdout)
    if args.json:
        print_json(reports[0] if len(reports) == 1 else reports)
    return worst


def _fmt_one(path: str, profile: Profile, args: argparse.Namespace) -> int:
    name = shown_name(path)
    try:
        text = read_program(path)
        canonical = format_source(text, profile=profile, filename=name, oneline=args.oneline)
    except RoboChatError as err:
        report(err)
        return exit_code(err)
    if args.check:
        if canonical != text:
            print(f"{name}: not in canonical form (robochat fmt --write {name})")
            return 1
    elif args.write:
        if canonical != text:
            write_text_atomic(path, canonical)
            print(f"{name}: formatted")
    else:
        print(canonical, end="")
    return 0


def _fmt(args: argparse.Namespace) -> int:
    """Print one file's canonical form, or ``--check`` / ``--write`` several; the worst code wins."""
    if not (args.check or args.write) and len(args.files) != 1:
        print("error: fmt prints one file; use --check or --write for several", file=sys.stderr)
        return 2
    if args.write and STDIN in args.files:
        print("error: fmt --write cannot write standard input back; leave out --write", file=sys.stderr)
        return 2
    profile = profile_from_args(args)
    return max(_fmt_one(path, profile, args) for path in args.files)


_BLOCKS = ("<n> REPEAT ... END", "<n> MACRO ... END", "<n> RUN", "RESET", "EXECUTE")
_EDITING = {"DELETE": "undo the last token", "CLEAR": "discard the unfinished program"}
_OUT_OF_BAND = {"ESTOP": "emergency stop, latches", "RESUME": "release the latch"}


def _tokens_json(profile: Profile) -> dict[str, Any]:
    return {
        "profile": profile.name,
        "path": profile.path,
        "digits": [str(d) for d in range(10)],
        "point": "POINT",
        "parameters": [
            {"name": p.name, "unit": p.unit, "default": p.default, "min": p.min, "max": p.max}
            for p in profile.parameters.values()
        ],
        "actions": [{"name": a.name, "reads": list(a.reads), "motion": a.motion} for a in profile.actions.values()],
        "blocks": list(_BLOCKS),
        "limits": {"max_repeat": profile.limits.max_repeat},
        "envelope": asdict(profile.envelope),
        "editing": dict(_EDITING),
        "out_of_band": dict(_OUT_OF_BAND),
    }


def _tokens(args: argparse.Namespace) -> int:
    profile = profile_from_args(args)
    if args.json:
        print_json(_tokens_json(profile))
        return 0
    print(f"profile {profile.name}" + (f" ({profile.path})" if profile.path else ""))
    print("digits:     0 1 2 3 4 5 6 7 8 9, POINT (decimal point)")
    print("parameters:")
    for spec in profile.parameters.values():
        print(f"  {spec.name:<14} {spec.unit:<5} default {spec.default:g}, range {spec.min:g} to {spec.max:g}")
    print("actions:")
    for a in profile.actions.values():
        reads = ", ".join(a.reads) if a.reads else "no parameters"
        print(f"  {a.name:<14} reads {reads}")
    print(f"blocks:     {', '.join(_BLOCKS)}")
    print(f"limits:     REPEAT count at most {profile.limits.max_repeat}")
    print(f"editing:    {', '.join(f'{k} ({v})' for k, v in _EDITING.items())}")
    print(f"out of band: {', '.join(f'{k} ({v})' for k, v in _OUT_OF_BAND.items())}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "check", help="check RoboChat files as run would (syntax, checks, safety envelope); prints ok or the error"
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="program files; - reads standard input")
    add_json_option(p)
    add_profile_option(p)
    p.set_defaults(func=_check)
    p = sub.add_parser("fmt", help="print a file in canonical form (comments and blank lines kept)")
    p.add_argument("files", nargs="+", metavar="FILE", help="program files; - reads standard input")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 and name each file not in canonical form")
    mode.add_argument("--write", action="store_true", help="rewrite the files in place (atomically)")
    p.add_argument("--oneline", action="store_true", help="one line per file, like the paper's Fig. 1")
    add_profile_option(p)
    p.set_defaults(func=_fmt)
    p = sub.add_parser("tokens", help="list the vocabulary of the active profile")
    add_json_option(p)
    add_profile_option(p)
    p.set_defaults(func=_tokens)
