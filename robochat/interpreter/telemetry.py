"""Telemetry beside the trace: what the robot did *during* each action, sampled at a fixed rate.

The trace holds one record per action (its end pose). A telemetry file (``run --telemetry
T.jsonl``) holds, as JSON lines:

* ``{"type": "sample", ...}`` every ``1 / rate`` s while a program runs (10 Hz by default):
  ``t`` (the session clock: robot seconds, as the trace), ``wall`` (Unix time, s), ``vehicle_t``
  (the vehicle's own clock, when it reports one), ``program``, ``pose`` (x, y, depth, heading),
  ``pose_source`` (``measured``, ``dead-reckoned``, or ``simulated``: from the simulator's
  model), and, where the backend reports them, ``roll``/``pitch``/``yaw`` (deg), ``mode``,
  ``armed`` and ``battery_v``;
* ``{"type": "planned", "program", "t0", "path": [[t, x, y, depth, heading], ...]}``: the plan
  of each program sampled at the same rate, to draw against (``robochat plot``).

A backend adds what it knows through an optional ``telemetry()`` method returning a mapping
with any of the keys ``roll``, ``pitch``, ``yaw``, ``mode``, ``armed``, ``battery_v``,
``vehicle_t`` (the MAVLink backend does). An instant backend (the simulator) runs a program in
no time, so its samples are taken afterwards from its model: the plan, which the simulator
follows exactly (:func:`sample_plan`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from robochat.errors import DataFileError
from robochat.interpreter.model import Pose
from robochat.interpreter.plan import Plan
from robochat.jsonl import JsonLinesWriter, iter_jsonl

__all__ = [
    "DEFAULT_RATE", "Sample", "TelemetryWriter", "planned_record", "read_telemetry", "rows",
    "sample_backend", "sample_plan",
]  # fmt: skip

#: Samples per second: at least the 5 Hz a dive log needs, within what ArduSub streams (ATTITUDE 10 Hz).
DEFAULT_RATE = 10.0
_EXTRA = ("roll", "pitch", "yaw", "mode", "armed", "battery_v")


@dataclass(frozen=True)
class Sample:
    """One telemetry sample (see the module docstring for the keys)."""

    t: float
    wall: float
    program: int
    pose: Pose
    pose_source: str
    vehicle_t: float | None = None
    roll: float | None = None
    pitch: float | None = None
    yaw: float | None = None
    mode: str | None = None
    armed: bool | None = None
    battery_v: float | None = None

    def to_json(self) -> dict[str, Any]:
        rec: dict[str, Any] = {
            "type": "sample", "t": round(self.t, 6), "wall": round(self.wall, 6), "program": self.program,
            "pose": {k: round(float(v), 6) for k, v in self.pose.as_dict().items()}, "pose_source": self.pose_source,
        }  # fmt: skip
        for key in ("vehicle_t", *_EXTRA):
            value = getattr(self, key)
            if value is not None:
                rec[key] = round(value, 6) if isinstance(value, float) else value
        return rec


def _finite(value: Any) -> float | None:
    return float(value) if _num(value) else None


def sample_backend(backend: Any, t: float, program: int) -> Sample:
    """Sample a real-time backend now: its ``pose``, ``pose_source`` and ``telemetry()``."""
    raw = getattr(backend, "pose", None)
    pose = raw if isinstance(raw, Pose) else Pose(*raw) if raw is not None else Pose(0.0, 0.0, 0.0, 0.0)
    source = getattr(backend, "pose_source", None)
    extra: Mapping[str, Any] = {}
    fn = getattr(backend, "telemetry", None)
    if callable(fn):
        got = fn()
        extra = got if isinstance(got, Mapping) else {}
    mode = extra.get("mode")
    armed = extra.get("armed")
    return Sample(
        t=t, wall=time.time(), program=program, pose=pose,
        pose_source=source if isinstance(source, str) else "measured",
        vehicle_t=_finite(extra.get("vehicle_t")), roll=_finite(extra.get("roll")),
        pitch=_finite(extra.get("pitch")), yaw=_finite(extra.get("yaw")),
        mode=str(mode) if mode is not None else None, armed=armed if isinstance(armed, bool) else None,
        battery_v=_finite(extra.get("battery_v")),
    )  # fmt: skip


def _times(t0: float, duration: float, rate: float) -> Iterator[float]:
    n = max(1, math.ceil(duration * rate))
    for k in range(n + 1):
        yield t0 + min(duration, k / rate)


def sample_plan(plan: Plan, t0: float, program: int, *, rate: float = DEFAULT_RATE, n_done: int | None = None,
                t_end: float | None = None, source: str = "simulated") -> list[Sample]:  # fmt: skip
    """Samples of ``plan`` run from session time ``t0`` (the simulator's model), up to ``t_end``
    (session time; default the plan's end). Wall times are now: the run took no time."""
    end = plan.duration if t_end is None else max(0.0, min(plan.duration, t_end - t0))
    wall = time.time()
    return [
        Sample(t=t, wall=wall, program=program, pose=plan.pose_at(t - t0), pose_source=source)
        for t in _times(t0, end, rate)
    ]


def planned_record(plan: Plan, t0: float, program: int, *, rate: float = DEFAULT_RATE) -> dict[str, Any]:
    """The ``planned`` record of a program: its plan sampled at ``rate``."""
    path = [[round(t, 6), *(round(float(v), 6) for v in plan.pose_at(t - t0))] for t in _times(t0, plan.duration, rate)]
    return {"type": "planned", "program": program, "t0": round(t0, 6), "path": path}


class TelemetryWriter(JsonLinesWriter):
    """Writes telemetry records to a path (created/truncated) or a text stream, flushed per line."""

    def __init__(self, target: str | Path | IO[str], *, rate: float = DEFAULT_RATE) -> None:
        if not (math.isfinite(rate) and 5.0 <= rate <= 100.0):
            raise ValueError(f"telemetry rate must be 5..100 Hz, got {rate!r}")
        super().__init__(target, what="the telemetry", compact=True)
        self.rate = rate
        self._next = -math.inf

    def __enter__(self) -> TelemetryWriter:
        return self

    def write_sample(self, sample: Sample) -> None:
        self.write(sample.to_json())

    def due(self, t: float) -> bool:
        """Whether a sample is due at session time ``t`` (robot seconds: under a SITL speed-up the
        rate holds on the vehicle's clock); if so it counts as taken."""
        if t < self._next:
            return False
        step = 1.0 / self.rate
        self._next = self._next + step if t - self._next < step else t + step
        return True


def read_telemetry(path: str | Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[dict[str, Any]]]:
    """(samples, planned, actions) of a telemetry or trace file, or of a file holding both; a bad
    line is a :class:`DataFileError` naming it."""
    samples: list[dict[str, Any]] = []
    planned: list[dict[str, Any]] = []
    actions: list[dict[str, Any]] = []
    for n, rec in iter_jsonl(path, "the telemetry"):
        if not isinstance(rec, dict):
            raise DataFileError("expected a JSON object", path=str(path), line=n)
        if "signal" in rec:  # a trace's signal to the diver: nothing to draw
            continue
        problem = _problem(rec)
        if problem:
            raise DataFileError(problem, path=str(path), line=n)
        kind = rec.get("type")
        (samples if kind == "sample" else planned if kind == "planned" else actions).append(rec)
    return samples, planned, actions


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _pose_ok(p: Any) -> bool:
    return isinstance(p, dict) and all(_num(p.get(k)) for k in ("x", "y", "depth", "heading"))


def _problem(rec: Mapping[str, Any]) -> str | None:
    kind = rec.get("type")
    if kind == "sample":
        if not _num(rec.get("t")) or not _pose_ok(rec.get("pose")):
            return 'a sample needs a finite "t" and a "pose" of finite x, y, depth, heading'
    elif kind == "planned":
        path = rec.get("path")
        if not _num(rec.get("t0")) or not isinstance(path, list) or not all(
            isinstance(row, list) and len(row) == 5 and all(_num(v) for v in row) for row in path
        ):
            return 'a planned record needs a finite "t0" and a "path" of [t, x, y, depth, heading] rows'
    elif kind is None:  # a trace record (an action)
        if not (_num(rec.get("t_start")) and _num(rec.get("t_end")) and _pose_ok(rec.get("pose"))):
            return 'a trace record needs finite "t_start", "t_end" and a "pose"'
    else:
        return f'unknown record type {str(kind)[:30]!r} (expected a trace record, "sample" or "planned")'
    return None


def rows(records: Sequence[Mapping[str, Any]]) -> list[tuple[float, float, float, float]]:
    """(t, x, y, depth) of sample records, in time order."""
    out = [(float(r["t"]), float(r["pose"]["x"]), float(r["pose"]["y"]), float(r["pose"]["depth"])) for r in records]
    return sorted(out)
