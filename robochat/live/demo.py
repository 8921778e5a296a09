"""``robochat demo``: a diver programs the paper's Fig. 1 square patrol, end to end.

The scene: the diver shows the cards ``4 REPEAT 9 0 ANGLE``, draws the gesture ``two`` with
the two gesture cards (it emits the digit ``2``), then shows ``DURATION TURN_LEFT
MOVE_FORWARD END EXECUTE``. That is exactly

    4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE

which the simulated robot swims as a square and ends where it started. The demo renders the
scene, watches it through the whole pipeline (markers, cards, gesture capture and
recognition, composer, robot on the video's clock) and writes into its folder: the rendered
``scene.avi``, the ``annotated.avi``, ``journal.jsonl``, ``trace.jsonl``, ``path.png``, and
``telemetry.jsonl`` with its page ``telemetry.png`` (the sampled path against the planned one).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robochat.gestures import GestureDatabase
from robochat.interpreter import read_trace
from robochat.interpreter.model import ORIGIN, Pose
from robochat.interpreter.plot import plot_telemetry, plot_trace
from robochat.language import Program, parse_program
from robochat.live.camera import watch
from robochat.live.dive import SessionResult
from robochat.live.feedback import FeedbackEvent
from robochat.vision.render import RenderResult, Script, render_video

__all__ = ["FIG1", "DemoResult", "fig1_script", "run_demo"]

FIG1 = "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE"


def fig1_script() -> Script:
    """Fig. 1 with the ``2`` drawn as a gesture, everything else on cards."""
    return Script().cards("4 REPEAT 9 0 ANGLE").gesture("two").cards("DURATION TURN_LEFT MOVE_FORWARD END EXECUTE")


@dataclass(frozen=True, eq=False)
class DemoResult:
    folder: Path
    render: RenderResult
    session: SessionResult
    expected: Program
    #: How close to the start the robot must end (m, deg): exact for the simulator; a real
    #: vehicle's measured square closes to within 0.5 m and 10 degrees.
    closure: tuple[float, float] = (1e-6, 1e-6)

    @property
    def ok(self) -> bool:
        """The diver's program is Fig. 1's, and the robot swam it back to the start."""
        p = self.session.pose
        return (
            list(self.session.programs) == [self.expected]
            and math.hypot(p.x, p.y) < self.closure[0]
            and abs(((p.heading + 180.0) % 360.0) - 180.0) < self.closure[1]
        )


def _telemetry_page(res: SessionResult, records: list[dict[str, Any]], folder: Path) -> None:
    """``telemetry.jsonl`` and ``telemetry.png``: each program's plan against the robot's samples.
    The simulator follows its plan exactly, so its samples are the plan's, up to where the trace
    ends (a cut program stops there); a real-time robot's demo has no samples (``run --telemetry``)."""
    from robochat.interpreter.plan import plan_program
    from robochat.interpreter.telemetry import TelemetryWriter, planned_record, read_telemetry, sample_plan

    instant = getattr(res.session.backend, "clock", "real") == "simulated"
    path = folder / "telemetry.jsonl"
    with TelemetryWriter(path) as out:
        i, before = 0, None
        for k, program in enumerate(res.programs, 1):
            pose = Pose(**records[i - 1]["pose"]) if i else ORIGIN
            plan = plan_program(program, profile=res.session.profile, pose=pose,
                                params=None if before is None else before.params_after,
                                macros=None if before is None else before.macros_after)  # fmt: skip
            mine = records[i : i + len(plan)]
            if not mine:
                break
            t0 = float(mine[0]["t_start"])
            out.write(planned_record(plan, t0, k))
            if instant:
                for sample in sample_plan(plan, t0, k, t_end=float(mine[-1]["t_end"])):
                    out.write_sample(sample)
            i, before = i + len(mine), plan
    samples, planned, _ = read_telemetry(path)
    plot_telemetry(samples, planned, records, folder / "telemetry.png", title="robochat demo telemetry")


def run_demo(
    out: str | Path = "robochat-demo",
    *,
    size: tuple[int, int] = (640, 480),
    fps: float = 15.0,
    seed: int = 2,
    database: str | Path | GestureDatabase | None = None,
    on_event: Callable[[FeedbackEvent], None] | None = None,
    progress: Callable[[str, int, int | None], None] | None = None,
    backend: Any = None,
) -> DemoResult:
    """Render, watch, run and plot the Fig. 1 scene into ``out``; see the module docstring."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    scene = folder / "scene.avi"
    on_frame = (lambda i, n: progress("rendering", i, n)) if progress is not None else None
    render = render_video(fig1_script(), scene, size=size, fps=fps, seed=seed, progress=on_frame)
    session = watch(
        scene,
        database=database,
        backend=backend,
        annotate=folder / "annotated.avi",
        journal=folder / "journal.jsonl",
        trace=folder / "trace.jsonl",
        on_event=on_event,
        progress=(lambda i, n, t: progress("watching", i, n)) if progress is not None else None,
        on_tail=(lambda i, n: progress("robot", i, n)) if progress is not None else None,
    )
    if progress is not None:
        progress("plotting", 0, 1)
    records = read_trace(folder / "trace.jsonl")
    plot_trace(records, folder / "path.png", title="robochat demo: Fig. 1 square patrol, programmed by a diver")
    _telemetry_page(session, records, folder)
    if progress is not None:
        progress("plotting", 1, 1)
    measured = backend is not None and getattr(backend, "clock", "real") != "simulated"
    return DemoResult(folder=folder, render=render, session=session, expected=parse_program(FIG1),
                      closure=(0.5, 10.0) if measured else (1e-6, 1e-6))  # fmt: skip
