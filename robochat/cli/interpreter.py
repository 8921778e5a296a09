"""``robochat plan`` and ``robochat run`` (registered by :mod:`robochat.cli`)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from types import FrameType

from robochat.cli.language import add_profile_option, profile_from_args
from robochat.fileio import read_text
from robochat.interpreter.backend import BackendSpecError, load_backend
from robochat.interpreter.events import ActionFinished, ActionStarted, Event, ProgramEmergencyStopped
from robochat.interpreter.model import ORIGIN
from robochat.interpreter.plan import Plan, plan_program
from robochat.interpreter.session import Session
from robochat.interpreter.trace import TraceWriter
from robochat.language import check_program, parse
from robochat.language.nodes import Script
from robochat.language.profile import Profile

__all__ = ["register"]


def _plans(script: Script, profile: Profile, source: str, filename: str) -> list[Plan]:
    """Plan every program of a file in order, as one session would run them."""
    macros: dict = {}
    params = profile.defaults()
    pose = ORIGIN
    plans = []
    for prog in script.programs:
        check_program(prog, profile=profile, macros=macros, source=source, filename=filename)
        plan = plan_program(
            prog, profile=profile, macros=macros, params=params, pose=pose, source=source, filename=filename
        )
        plans.append(plan)
        macros, params, pose = dict(plan.macros_after), dict(plan.params_after), plan.end_pose
    return plans


def _totals(plans: list[Plan]) -> str:
    n = sum(len(p) for p in plans)
    dur = sum(p.duration for p in plans)
    depth = max((p.max_depth for p in plans), default=0.0)
    dist = sum(p.distance for p in plans)
    return f"{n} action{'' if n == 1 else 's'}, {dur:.2f} s, max depth {depth:.2f} m, distance {dist:.2f} m"


def _fmt_params(params: dict[str, float]) -> str:
    return " ".join(f"{k}={v:g}" for k, v in params.items())


def _plan(args: argparse.Namespace) -> int:
    profile = profile_from_args(args)
    text = read_text(args.file, "the program")
    script = parse(text, profile=profile, filename=args.file)
    plans = _plans(script, profile, text, args.file)
    seq, t0 = 0, 0.0
    out = sys.stdout
    for k, plan in enumerate(plans, 1):
        print(f"program {k}: {_totals([plan])}", file=out)
        if not args.totals:
            print(f"  {'seq':>5}  {'action':<14} {'params':<28} {'t_start':>8} {'t_end':>8}"
                  f" {'x':>8} {'y':>8} {'depth':>7} {'heading':>7}", file=out)  # fmt: skip
            for a in plan:
                p = a.pose
                print(
                    f"  {seq + a.seq:>5}  {a.name:<14} {_fmt_params(a.params):<28} {t0 + a.t_start:>8.2f}"
                    f" {t0 + a.t_end:>8.2f} {p.x:>8.2f} {p.y:>8.2f} {p.depth:>7.2f} {p.heading:>7.1f}",
                    file=out,
                )
        seq += len(plan)
        t0 += plan.duration
    print(f"total: {len(plans)} program{'s' if len(plans) != 1 else ''}, {_totals(plans)}", file=out)
    return 0


def _printer(quiet: bool, starts: bool):  # type: ignore[no-untyped-def]
    def show(ev: Event) -> None:
        if quiet and isinstance(ev, ActionStarted | ActionFinished):
            return
        if isinstance(ev, ActionStarted) and not starts:  # instant: the finished line says it all
            return
        print(ev.describe(), flush=True)

    return show


def _run(args: argparse.Namespace) -> int:
    profile = profile_from_args(args)
    text = read_text(args.file, "the program")
    if args.backend == "sim":
        backend = load_backend("sim", realtime=args.realtime, time_scale=args.time_scale)
    else:
        if args.realtime:
            raise BackendSpecError("--realtime applies to the simulator (--backend sim) only")
        if os.getcwd() not in sys.path:  # let `module:Class` name a module next to the user
            sys.path.insert(0, os.getcwd())
        backend = load_backend(args.backend)
    script = parse(text, profile=profile, filename=args.file)
    _plans(script, profile, text, args.file)  # refuse the whole file before anything moves
    keep = args.plot is not None
    trace = TraceWriter(args.trace, keep=keep) if args.trace else (TraceWriter(keep=True) if keep else None)
    session = Session(backend, profile=profile, trace=trace)
    stopped: list[float] = []

    def note_stop(ev: Event) -> None:
        if isinstance(ev, ProgramEmergencyStopped):
            stopped.append(ev.t)

    session.subscribe(_printer(args.quiet, starts=getattr(backend, "clock", "real") != "simulated"))
    session.subscribe(note_stop)

    def on_sigint(signum: int, frame: FrameType | None) -> None:
        if session.estop.latched:  # a second Ctrl-C: the backend did not stop; give up waiting
            signal.default_int_handler(signum, frame)
        session.estop.trigger("SIGINT (Ctrl-C)")

    previous = signal.signal(signal.SIGINT, on_sigint)
    status = 0
    try:
        with session:
            for prog in script.programs:
                if session.estop.latched:
                    print("emergency stop latched: the remaining programs do not run", file=sys.stderr)
                    status = 1
                    break
                ex = session.run_async(session.plan(prog, source=text, filename=args.file))
                while ex.wait(0.05) is None:  # short waits: SIGINT is handled on this thread
                    pass
                result = ex.result
                assert result is not None
                if not result.ok:
                    print(f"error: {result.error}", file=sys.stderr)
                    status = 1
                    break
    finally:
        signal.signal(signal.SIGINT, previous)
    if args.plot is not None and trace is not None:
        from robochat.interpreter.plot import plot_trace

        plot_trace(trace.records, args.plot, title=os.path.basename(args.file),
                   stopped_at=stopped[0] if stopped else None)  # fmt: skip
        print(f"plot: {args.plot}")
    if status == 0:
        n = session.actions
        print(f"done: {n} action{'' if n == 1 else 's'}, {session.time:.2f} s")
    return status


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``plan`` and ``run``."""
    p = sub.add_parser("plan", help="expand a RoboChat file into actions, with times, poses and totals")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--totals", action="store_true", help="print only the totals of each program")
    add_profile_option(p)
    p.set_defaults(func=_plan)

    p = sub.add_parser("run", help="run a RoboChat file on a robot backend (the simulator by default)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--trace", metavar="OUT.jsonl", help="write one JSON line per executed action")
    p.add_argument("--plot", metavar="OUT.png", help="draw the path (top view, depth over time)")
    p.add_argument("--backend", default="sim", metavar="sim|module:Class",
                   help="robot backend: the simulator (default) or a class with perform() and stop()")  # fmt: skip
    p.add_argument("--realtime", action="store_true", help="the simulator takes real time (Ctrl-C stops it)")
    p.add_argument("--time-scale", type=float, default=1.0, metavar="X",
                   help="with --realtime: run X times faster than real time")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="print program events only, not every action")
    add_profile_option(p)
    p.set_defaults(func=_run)
