"""``robochat plan`` and ``robochat run`` (registered by :mod:`robochat.cli`)."""

from __future__ import annotations

import argparse
import logging
import os
import sys
from typing import Any

from robochat.backends.loader import BackendSpecError
from robochat.cli._logging import add_quiet_option
from robochat.cli._output import print_json, read_program, shown_name
from robochat.cli._signals import stop_signals
from robochat.cli._values import distinct_outputs, positive
from robochat.cli.backends import add_backend_arguments, backend_from_args, close_backend
from robochat.cli.language import add_json_option, add_profile_option, profile_from_args
from robochat.interpreter.events import ActionFinished, ActionStarted, Event, ProgramEmergencyStopped
from robochat.interpreter.execution import RunResult
from robochat.interpreter.model import Pose
from robochat.interpreter.plan import Plan
from robochat.interpreter.script import plan_script
from robochat.interpreter.session import Session
from robochat.interpreter.telemetry import TelemetryWriter, planned_record, sample_backend, sample_plan
from robochat.interpreter.trace import TraceWriter, trace_record
from robochat.language import parse
from robochat.language.nodes import Script
from robochat.language.profile import Profile

__all__ = ["register"]

_log = logging.getLogger(__name__)


def _totals(plans: list[Plan]) -> str:
    n = sum(len(p) for p in plans)
    dur = sum(p.duration for p in plans)
    depth = max((p.max_depth for p in plans), default=0.0)
    dist = sum(p.distance for p in plans)
    return f"{n} action{'' if n == 1 else 's'}, {dur:.2f} s, max depth {depth:.2f} m, distance {dist:.2f} m"


def _fmt_params(params: dict[str, float]) -> str:
    return " ".join(f"{k}={v:g}" for k, v in params.items())


def _plans(path: str, profile: Profile) -> tuple[Script, str, list[Plan]]:
    """Read, parse and plan a whole file: refused before anything moves (``-``: stdin)."""
    name = shown_name(path)
    text = read_program(path)
    script = parse(text, profile=profile, filename=name)
    plans = plan_script(script, profile=profile, source=text, filename=name)
    for warning in (w for p in plans for w in p.warnings):
        print(f"warning: {name}: {warning}", file=sys.stderr)
    return script, text, plans


def _plan_json(name: str, plans: list[Plan]) -> dict[str, Any]:
    """The plan as JSON: each program's totals and its ``planned`` actions, with the trace's keys
    (``seq`` and times counted over the whole file, as ``run`` would write them)."""
    seq, t0 = 0, 0.0
    programs = []
    for k, plan in enumerate(plans, 1):
        actions = [trace_record(seq + a.seq, a.command, t0 + a.t_start, t0 + a.t_end, a.pose) for a in plan]
        programs.append({"program": k, **plan.totals(), "planned": actions})
        seq += len(plan)
        t0 += plan.duration
    totals = {
        "programs": len(plans),
        "actions": seq,
        "duration": t0,
        "max_depth": max((p.max_depth for p in plans), default=0.0),
        "distance": sum(p.distance for p in plans),
    }
    return {"file": name, "programs": programs, "totals": totals}


def _plan(args: argparse.Namespace) -> int:
    profile = profile_from_args(args)
    _script, _text, plans = _plans(args.file, profile)
    if args.json:
        doc = _plan_json(shown_name(args.file), plans)
        if args.totals:
            for prog in doc["programs"]:
                del prog["planned"]
        print_json(doc)
        return 0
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


def _run_json(
    name: str, session: Session, script: Script, results: list[RunResult], args: argparse.Namespace
) -> dict[str, Any]:
    """The summary of ``run --json``: how each program ended and where the robot is."""
    ran = [r.to_json() for r in results]
    failed = next((r.status for r in results if not r.ok), None)
    # a program not run at all was refused by a latched e-stop
    status = failed or ("finished" if len(results) == len(script.programs) else "estopped")
    return {
        "file": name,
        "ok": status == "finished",
        "status": status,
        "programs": len(script.programs),
        "ran": ran,
        "actions": session.actions,
        "time": session.time,
        "pose": Pose(*session.pose).as_dict(),
        "trace": args.trace,
        "plot": args.plot,
    }


def _printer(quiet: bool, starts: bool):  # type: ignore[no-untyped-def]
    def show(ev: Event) -> None:
        if quiet and isinstance(ev, ActionStarted | ActionFinished):
            return
        if isinstance(ev, ActionStarted) and not starts:  # instant: the finished line says it all
            return
        print(ev.describe(), flush=True)

    return show


def _sampled_after(tele: TelemetryWriter, backend: Any, session: Session, ex: Any, result: RunResult) -> None:
    """After a program: an instant backend's samples from its model (it took no time), a
    real-time one's last sample (where it stopped)."""
    if getattr(backend, "clock", "real") == "simulated":
        for sample in sample_plan(ex.plan, ex.t0, ex.program, rate=tele.rate, t_end=result.t_end):
            tele.write_sample(sample)
    else:
        tele.write_sample(sample_backend(backend, session.now(), ex.program))


def _backend_file(spec: str) -> str | None:
    """The file of a ``path/to/file.py:Class`` backend spec."""
    where, _, _ = spec.rpartition(":")
    return where if where.endswith(".py") else None


def _run(args: argparse.Namespace) -> int:
    distinct_outputs(
        {"the program": args.file, "--profile": args.profile, "--backend": _backend_file(args.backend)},
        {"--trace": args.trace, "--plot": args.plot, "--telemetry": args.telemetry},
    )
    profile = profile_from_args(args)
    name = shown_name(args.file)
    script, text, _ = _plans(args.file, profile)  # refuse the whole file before anything moves
    if args.time_scale is not None and not (args.backend == "sim" and args.realtime):
        # Only the real-time simulator has a clock to speed up; anywhere else it would be ignored.
        raise BackendSpecError("--time-scale applies to the real-time simulator only (--backend sim --realtime)")
    if args.backend == "sim":
        scale = 1.0 if args.time_scale is None else args.time_scale
        backend = backend_from_args(args, profile, realtime=args.realtime, time_scale=scale)
    else:
        if args.realtime:
            raise BackendSpecError("--realtime applies to the simulator (--backend sim) only")
        backend = backend_from_args(args, profile)
    keep = args.plot is not None
    trace = TraceWriter(args.trace, keep=keep) if args.trace else (TraceWriter(keep=True) if keep else None)
    session = Session(backend, profile=profile, trace=trace)
    tele = TelemetryWriter(args.telemetry) if args.telemetry else None
    stopped: list[float] = []

    def note_stop(ev: Event) -> None:
        if isinstance(ev, ProgramEmergencyStopped):
            stopped.append(ev.t)

    if args.json:  # stdout holds the JSON summary alone; the events go to the log (-v shows them)
        session.subscribe(lambda ev: _log.info("%s", ev.describe().strip()))
    else:
        session.subscribe(_printer(args.quiet, starts=getattr(backend, "clock", "real") != "simulated"))
    session.subscribe(note_stop)

    def on_stop(reason: str) -> None:  # SIGINT, SIGTERM, SIGHUP: the e-stop (a second one: stop waiting)
        session.estop.trigger(reason)
        if session.state == "running":
            try:
                print(f"emergency stop ({reason}): stopping the robot; Ctrl-C again stops waiting for it",
                      file=sys.stderr)  # fmt: skip
            except (OSError, RuntimeError):  # the terminal is gone (SIGHUP)
                pass

    status = 0
    results: list[RunResult] = []
    with stop_signals(on_stop):
        try:  # connect now: an unreachable robot is reported before anything moves
            session.connect()
        except BaseException:
            close_backend(backend)
            raise
        gave_up = False
        try:
            for prog in script.programs:
                if session.estop.latched:
                    print("emergency stop latched: the remaining programs do not run", file=sys.stderr)
                    status = 1
                    break
                ex = session.run_async(session.plan(prog, source=text, filename=name))
                if tele is not None:
                    tele.write(planned_record(ex.plan, ex.t0, ex.program, rate=tele.rate))
                while ex.wait(0.01 if tele is not None else 0.05) is None:  # SIGINT is handled on this thread
                    if tele is not None and tele.due(now := session.now()):
                        tele.write_sample(sample_backend(backend, now, ex.program))
                result = ex.result()
                if tele is not None:
                    _sampled_after(tele, backend, session, ex, result)
                results.append(result)
                if not result.ok:
                    print(f"error: {result.error}", file=sys.stderr)
                    status = 1
                    break
        except KeyboardInterrupt:
            if not session.estop.latched:
                raise
            gave_up = True  # the second signal (see stop_signals)
        if not gave_up:
            try:  # waits for the program to end and the backend to close (a vehicle: disarmed)
                session.close()
            except KeyboardInterrupt:  # the second signal while it waited: say so, never "interrupted" alone
                if not session.estop.latched:
                    raise
                gave_up = True
        if gave_up:
            session.close(timeout=0)
            fs = getattr(backend, "failsafes", None)  # the MAVLink backend says what the vehicle will do
            then = f"; {fs.after_death()}" if fs is not None else ""
            print(
                "error: a second Ctrl-C or signal: the robot has not confirmed the stop since the emergency stop; "
                f"no longer waiting for it (the robot may still be moving, a vehicle still armed{then})",
                file=sys.stderr,
            )
            return 130
        if tele is not None:
            tele.close()
    if args.plot is not None and trace is not None:
        from robochat.interpreter.plot import plot_trace

        plot_trace(trace.records, args.plot, title=os.path.basename(name),
                   stopped_at=stopped[0] if stopped else None)  # fmt: skip
        if not args.json:
            print(f"plot: {args.plot}")
    if args.json:
        print_json(_run_json(name, session, script, results, args))
    elif status == 0:
        n = session.actions
        print(f"done: {n} action{'' if n == 1 else 's'}, {session.time:.2f} s")
    return status


def _plot(args: argparse.Namespace) -> int:
    from robochat.interpreter.plot import plot_telemetry
    from robochat.interpreter.telemetry import read_telemetry

    distinct_outputs({f"the input {f}": f for f in args.files}, {"--out": args.out})
    samples: list[dict[str, Any]] = []
    planned: list[dict[str, Any]] = []
    actions: list[dict[str, Any]] = []
    for f in args.files:
        s, p, a = read_telemetry(f)
        samples += s
        planned += p
        actions += a
    out = plot_telemetry(samples, planned, actions, args.out, title=os.path.basename(args.files[0]))
    print(f"plot: {out} ({len(samples)} samples, {len(planned)} planned program(s), {len(actions)} actions)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``plan``, ``run`` and ``plot``."""
    p = sub.add_parser("plan", help="expand a RoboChat file into actions, with times, poses and totals")
    p.add_argument("file", metavar="FILE", help="a program file; - reads standard input")
    p.add_argument("--totals", action="store_true", help="print only the totals of each program")
    add_json_option(p)
    add_profile_option(p)
    p.set_defaults(func=_plan)

    p = sub.add_parser("run", help="run a RoboChat file on a robot backend (the simulator by default)")
    p.add_argument("file", metavar="FILE", help="a program file; - reads standard input")
    p.add_argument("--trace", metavar="OUT.jsonl", help="write one JSON line per executed action")
    p.add_argument("--plot", metavar="OUT.png", help="draw the path (top view, depth over time)")
    p.add_argument("--telemetry", metavar="OUT.jsonl",
                   help="sample the robot at 10 Hz as it runs (pose, attitude, mode, battery)")  # fmt: skip
    add_backend_arguments(p)
    p.add_argument("--realtime", action="store_true", help="the simulator takes real time (Ctrl-C stops it)")
    p.add_argument("--time-scale", type=positive("times faster than real time"), default=None, metavar="X",
                   help="with --realtime: run X times faster than real time")  # fmt: skip
    add_quiet_option(p, "print program events only, not every action")
    add_json_option(p)
    add_profile_option(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("plot", help="draw a telemetry file (and/or a trace): the sampled path against the planned one")
    p.add_argument("files", nargs="+", metavar="TRACE", help="telemetry (run --telemetry) and/or trace files")
    p.add_argument("--out", required=True, metavar="OUT.png", help="the PNG to write")
    p.set_defaults(func=_plot)
