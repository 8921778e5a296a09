"""Draw a trace: the path seen from above, and depth over time, with the actions labelled.

Uses matplotlib's Agg backend (no display needed). Input is trace records (the JSON objects
of :mod:`robochat.interpreter.trace`) and the pose the robot started from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from robochat.errors import SourceError
from robochat.fileio import atomic_write
from robochat.interpreter.model import ORIGIN, Pose

__all__ = ["plot_telemetry", "plot_trace", "trace_figure"]

# One colour per kind of motion, read from the pose change (so a user's actions get one too).
_KIND_COLOURS = {
    "swim": "#1f77b4",
    "turn": "#ff7f0e",
    "vertical": "#2ca02c",
    "still": "#7f7f7f",
}
_MAX_LABELS = 40


def _kind(before: Pose, after: Pose) -> str:
    if abs(after.x - before.x) + abs(after.y - before.y) > 1e-9:
        return "swim"
    if abs(after.depth - before.depth) > 1e-9:
        return "vertical"
    if abs(after.heading - before.heading) > 1e-9:
        return "turn"
    return "still"


_SHORT = {
    "MOVE_FORWARD": "fwd", "MOVE_BACKWARD": "back", "TURN_LEFT": "left", "TURN_RIGHT": "right",
    "TAKE_PICTURE": "photo", "GOTO_DEPTH": "goto", "ASCEND": "up", "DESCEND": "down",
}  # fmt: skip


def _short(name: str) -> str:
    return _SHORT.get(name, name.replace("_", " ").lower())


def plot_trace(
    records: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    start: Pose = ORIGIN,
    title: str = "RoboChat run",
    stopped_at: float | None = None,
) -> Path:
    """Write a PNG of ``records`` (trace objects) to ``path``; returns the path.

    ``stopped_at`` (session time, s) marks an emergency stop on the depth panel.
    """
    fig = trace_figure(records, start=start, title=title, stopped_at=stopped_at)
    return _save(fig, path, fig.get_facecolor())


def _save(fig: Any, path: str | Path, facecolor: Any) -> Path:
    """Write ``fig`` to ``path`` in the format its suffix names (PNG without one), atomically
    (the old plot stays, or the whole new one is there), and close it."""
    import matplotlib.pyplot as plt

    out = Path(path)
    try:
        with atomic_write(out, binary=True) as f:
            fig.savefig(f, facecolor=facecolor, format=out.suffix.lstrip(".").lower() or "png")
    except OSError as exc:
        raise SourceError(f"{out}: cannot write the plot ({exc.strerror or exc})") from exc
    finally:
        plt.close(fig)
    return out


def trace_figure(
    records: Sequence[Mapping[str, Any]],
    *,
    start: Pose = ORIGIN,
    title: str = "RoboChat run",
    stopped_at: float | None = None,
) -> Any:
    """The matplotlib figure of :func:`plot_trace` (Agg backend; close it when done)."""
    poses = [Pose(*start)] + [Pose(**{k: float(r["pose"][k]) for k in ("x", "y", "depth", "heading")}) for r in records]
    t0 = float(records[0]["t_start"]) if records else 0.0
    fig, top, side = _panels()
    fig.patch.set_facecolor("white")
    for ax in (top, side):
        for spine in ax.spines.values():
            spine.set_visible(False)
    _top_view(top, records, poses, stopped=stopped_at is not None)
    end = _depth_view(side, records, poses, t0, stopped_at)
    dist = sum(math.dist((a.x, a.y, a.depth), (b.x, b.y, b.depth)) for a, b in zip(poses, poses[1:], strict=False))
    fig.suptitle(f"{title}: {len(records)} actions, {end - t0:.1f} s, {dist:.2f} m travelled", fontsize=12)
    return fig


def _panels() -> tuple[Any, Any, Any]:
    """A figure (Agg backend) with its two panels side by side, the top view and depth over
    time, on a light background with a white grid: (figure, top, side)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 5.6), dpi=110, layout="constrained")
    grid = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.35])
    top, side = fig.add_subplot(grid[0]), fig.add_subplot(grid[1])
    for ax in (top, side):
        ax.set_facecolor("#f4f8fb")
        ax.grid(True, color="white", linewidth=1.2)
    return fig, top, side


def _top_view(top: Any, records: Sequence[Mapping[str, Any]], poses: list[Pose], *, stopped: bool) -> None:
    """Stage of :func:`trace_figure`: the path seen from above, each swim an arrow and each
    depth change a dot, labelled (repeats of one spot counted, not stacked), the heading after
    each action, the start and the end (and the e-stop there when ``stopped``)."""
    from matplotlib.lines import Line2D

    xs = [p.x for p in poses]
    ys = [p.y for p in poses]
    labelled = _top_marks(top, records, poses)
    span = max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    spots = list(labelled.items())
    step = max(1, len(spots) // _MAX_LABELS)
    for (mx, my), texts in spots[::step]:
        text = texts[0] if len(texts) == 1 else f"{texts[0]} (x{len(texts)})"
        top.annotate(
            text, (mx, my), xytext=(5, 5), textcoords="offset points", fontsize=7.5, color="#1b2a3a",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "#c9d6e2", "alpha": 0.85},
        )  # fmt: skip
    # heading ticks after each action: where the robot faces
    tick = 0.05 * span
    for p in poses[:: max(1, len(poses) // 60)] + [poses[-1]]:
        r = math.radians(p.heading)
        top.plot([p.x, p.x + tick * math.cos(r)], [p.y, p.y + tick * math.sin(r)], color="#ff7f0e", lw=1.3)
    top.plot(xs[0], ys[0], "o", ms=16, mfc="none", mew=2.5, color="#2ca02c", zorder=7, label="start")
    top.plot(xs[-1], ys[-1], "s", ms=9, color="#d62728", zorder=6, label="end")
    top.set_aspect("equal", adjustable="datalim")
    top.margins(0.12)
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("Top view (heading 0 along +x, counter-clockwise positive)", fontsize=10)
    top.legend(
        handles=[
            Line2D([], [], color=_KIND_COLOURS["swim"], lw=2.2, label="swim"),
            Line2D([], [], color="#ff7f0e", lw=1.3, label="heading after action"),
            Line2D([], [], marker="o", ls="", mfc="none", mew=2, color="#2ca02c", label="start"),
            Line2D([], [], marker="s", ls="", color="#d62728", label="end"),
        ],
        loc="best", fontsize=8, framealpha=0.9,
    )  # fmt: skip
    if stopped:
        top.annotate("E-STOP", (xs[-1], ys[-1]), xytext=(8, -12), textcoords="offset points", color="#d62728",
                     fontsize=9, fontweight="bold")  # fmt: skip


def _top_marks(
    top: Any, records: Sequence[Mapping[str, Any]], poses: list[Pose]
) -> dict[tuple[float, float], list[str]]:
    """Each swim's arrow and each depth change's dot on the top view; returns the labels of the
    spots where something visible happens (a swim at its midpoint, a depth change at its spot)."""
    labelled: dict[tuple[float, float], list[str]] = {}
    for i, rec in enumerate(records):
        a, b = poses[i], poses[i + 1]
        kind = _kind(a, b)
        if kind == "swim":
            top.annotate(
                "", xy=(b.x, b.y), xytext=(a.x, a.y),
                arrowprops={"arrowstyle": "-|>", "color": _KIND_COLOURS["swim"], "lw": 2.2,
                            "shrinkA": 0, "shrinkB": 0, "mutation_scale": 14},
            )  # fmt: skip
            spot = (round((a.x + b.x) / 2, 3), round((a.y + b.y) / 2, 3))
            labelled.setdefault(spot, []).append(f"{rec['seq']} {_short(str(rec['action']))}")
        elif kind == "vertical":
            top.plot(b.x, b.y, "o", ms=7, color=_KIND_COLOURS["vertical"], zorder=4)
            spot = (round(b.x, 3), round(b.y, 3))
            labelled.setdefault(spot, []).append(f"{rec['seq']} {_short(str(rec['action']))} {b.depth:g} m")
    return labelled


def _depth_view(
    side: Any, records: Sequence[Mapping[str, Any]], poses: list[Pose], t0: float, stopped_at: float | None
) -> float:
    """Stage of :func:`trace_figure`: depth over time, each action's span shaded by what it
    does and named along the top, the surface, and the e-stop at ``stopped_at``. Returns the
    time the last action ends."""
    from matplotlib.patches import Patch

    ts = [t0] + [float(r["t_end"]) for r in records]
    ds = [p.depth for p in poses]
    tmax = max(ts[-1], t0 + 1e-9)
    for i, rec in enumerate(records):
        t_a, t_b = float(rec["t_start"]), float(rec["t_end"])
        kind = _kind(poses[i], poses[i + 1])
        if t_b > t_a:
            side.axvspan(t_a, t_b, color=_KIND_COLOURS[kind], alpha=0.13, lw=0)
    side.plot(ts, ds, color="#12355b", lw=2.2, marker="o", ms=3.5, zorder=4)
    side.invert_yaxis()
    dmax = max(max(ds), 1.0)
    side.set_ylim(dmax * 1.15, -0.08 * dmax)
    side.axhline(0.0, color="#5fa8d3", lw=1.5, ls="--")
    side.text(t0, 0.0, " surface", va="bottom", fontsize=8, color="#2a7ab0")
    _action_names(side, records, (tmax - t0) / 45)  # labels closer than that would overlap
    if stopped_at is not None:
        side.axvline(stopped_at, color="#d62728", lw=2)
        side.text(stopped_at, 0.5 * dmax, "E-STOP ", color="#d62728", fontsize=9, fontweight="bold",
                  ha="right", rotation=90, va="center")  # fmt: skip
    side.set_xlim(t0, tmax + 0.02 * (tmax - t0))
    side.set_xlabel("time (s)")
    side.set_ylabel("depth (m)")
    # Matplotlib lifts the title above the action labels on the top axis by itself; an extra pad
    # would float it up to the figure's title, away from its own panel.
    side.set_title("Depth over time (shaded: what each action does)", fontsize=10)
    side.legend(
        handles=[Patch(color=c, alpha=0.35, label=k) for k, c in _KIND_COLOURS.items()],
        loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=4, fontsize=8, frameon=False,
    )  # fmt: skip
    return ts[-1]


def _action_names(side: Any, records: Sequence[Mapping[str, Any]], gap: float) -> None:
    """The actions' names along the top of the depth panel, at their midpoints, skipping any
    closer than ``gap`` seconds to the one before."""
    ticks: list[float] = []
    names: list[str] = []
    for rec in records:
        mid = (float(rec["t_start"]) + float(rec["t_end"])) / 2
        if ticks and mid - ticks[-1] < gap:
            continue
        ticks.append(mid)
        names.append(f"{rec['seq']} {_short(str(rec['action']))}")
    labels = side.secondary_xaxis("top")
    labels.set_xticks(ticks, names, rotation=90, fontsize=7, color="#1b2a3a")
    labels.tick_params(length=0, pad=2)
    for spine in labels.spines.values():
        spine.set_visible(False)


def plot_telemetry(
    samples: Sequence[Mapping[str, Any]],
    planned: Sequence[Mapping[str, Any]],
    actions: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    title: str = "RoboChat telemetry",
) -> Path:
    """Write a PNG of the sampled path against the planned one (top view) and of depth over time
    (:mod:`robochat.interpreter.telemetry` records; ``actions`` are trace records, whose end
    poses are marked). Returns the path. :class:`SourceError` if there is nothing to draw."""
    from robochat.interpreter.telemetry import rows

    got = rows(samples)
    plan = sorted((float(r[0]), float(r[1]), float(r[2]), float(r[3])) for p in planned for r in p["path"])
    ends = sorted((float(a["t_end"]), float(a["pose"]["x"]), float(a["pose"]["y"]), float(a["pose"]["depth"]))
                  for a in actions)  # fmt: skip
    if not (got or plan or ends):
        raise SourceError(f"{path}: nothing to draw (no samples, plan or trace records)")
    fig, top, side = _panels()
    _sampled_against_planned(top, side, got, plan, ends)
    rate = (len(got) - 1) / (got[-1][0] - got[0][0]) if len(got) > 1 and got[-1][0] > got[0][0] else 0.0
    miss = math.dist(got[-1][1:3], plan[-1][1:3]) if got and plan else None
    bits = [f"{len(got)} samples" + (f" ({rate:.1f} Hz)" if rate else "")]
    if miss is not None:
        bits.append(f"end {miss:.2f} m from the plan's")
    fig.suptitle(f"{title}: {', '.join(bits)}", fontsize=12)
    return _save(fig, path, "white")


def _sampled_against_planned(
    top: Any,
    side: Any,
    got: Sequence[Sequence[float]],
    plan: Sequence[Sequence[float]],
    ends: Sequence[Sequence[float]],
) -> None:
    """Stage of :func:`plot_telemetry`: the sampled path (``got``, rows t, x, y, depth ...)
    against the planned one, and the action ends, in the top view and over time."""
    if plan:
        top.plot([r[1] for r in plan], [r[2] for r in plan], "--", color="#7f7f7f", lw=1.8, label="planned")
        side.plot([r[0] for r in plan], [r[3] for r in plan], "--", color="#7f7f7f", lw=1.8, label="planned")
    if got:
        top.plot([r[1] for r in got], [r[2] for r in got], "-", color="#1f77b4", lw=2.0, label="sampled")
        side.plot([r[0] for r in got], [r[3] for r in got], "-", color="#12355b", lw=2.0, label="sampled")
        top.plot(got[0][1], got[0][2], "o", ms=12, mfc="none", mew=2, color="#2ca02c", label="start")
        top.plot(got[-1][1], got[-1][2], "s", ms=8, color="#d62728", label="end")
    if ends:
        top.plot([r[1] for r in ends], [r[2] for r in ends], "x", color="#ff7f0e", ms=7, mew=2, label="action ends")
        side.plot([r[0] for r in ends], [r[3] for r in ends], "x", color="#ff7f0e", ms=7, mew=2, label="action ends")
    top.set_aspect("equal", adjustable="datalim")
    top.margins(0.12)
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("Top view: sampled against planned", fontsize=10)
    top.legend(loc="best", fontsize=8, framealpha=0.9)
    side.invert_yaxis()
    side.axhline(0.0, color="#5fa8d3", lw=1.5, ls="--")
    side.set_xlabel("time (s)")
    side.set_ylabel("depth (m)")
    side.set_title("Depth over time", fontsize=10)
    side.legend(loc="best", fontsize=8, framealpha=0.9)
