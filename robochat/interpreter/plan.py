"""Plan before moving: expand a program into the actions it will perform, with their
parameters, durations and predicted poses, and check the safety envelope.

There are no conditionals in RoboChat, so the whole program can be expanded before the robot
moves. Semantics (issue 3; the source paper's Fig. 1): parameters persist (across REPEAT
iterations and programs of a session); an action reads them when it runs; RESET restores the
profile's defaults; REPEAT runs its body n times in order; MACRO stores; RUN expands.

Durations (seconds) the planner gives each motion:

* forward, backward, ascend, descend: DURATION, covering SPEED x DURATION metres;
* turn_left, turn_right: DURATION; a turn with DURATION 0 takes ANGLE / envelope.turn_rate
  (a robot cannot turn in no time);
* goto_depth: |DEPTH - current depth| / envelope.vertical_speed;
* surface: current depth / envelope.vertical_speed;
* hover: DURATION;
* stop, none (e.g. TAKE_PICTURE, a user's LIGHTS_ON): DURATION if the action reads it,
  otherwise 0.

A motion that needs a parameter its action does not read (a profile may declare a forward
motion reading only SPEED) uses that parameter's profile default.

A profile with ``[dynamics]`` (the shipped ``bluerov2``) plans what the vehicle really does
instead: moves speed up, settle and stop a little short, turns run at the vehicle's turn rate,
depth changes settle, and a SPEED beyond the vehicle's top speed is refused (or clamped, with a
warning in :attr:`Plan.warnings`); see :mod:`robochat.interpreter.dynamics`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from robochat.interpreter.expand import TOLERANCE, Expander, Poses, exceeds
from robochat.interpreter.expansion import Expansion
from robochat.interpreter.model import ORIGIN, Command, Pose, advance
from robochat.language.nodes import MacroDef, Program
from robochat.language.profile import Profile, default_profile

__all__ = ["TOLERANCE", "Plan", "PlannedAction", "Poses", "exceeds", "plan_program", "state_after"]


@dataclass(frozen=True)
class PlannedAction:
    """One action of a plan: ``seq`` counts from 1; times are seconds from the program start;
    ``pose`` is the predicted pose after the action."""

    seq: int
    command: Command
    t_start: float
    t_end: float
    pose: Pose

    @property
    def name(self) -> str:
        return self.command.name

    @property
    def params(self) -> dict[str, float]:
        return self.command.params


@dataclass(frozen=True)
class Plan:
    """A program expanded into actions. Columnar (``commands``, ``t_end``, ``poses``) so a
    100,000-action plan stays cheap; index or iterate it to get :class:`PlannedAction` items.

    ``params_after`` and ``macros_after`` are the session's parameters and macro table once the
    program has run to the end.
    """

    program: Program
    commands: tuple[Command, ...]
    t_end: Sequence[float]
    poses: Poses
    start_pose: Pose
    params_before: Mapping[str, float]
    params_after: Mapping[str, float]
    macros_before: Mapping[int, MacroDef]
    macros_after: Mapping[int, MacroDef]
    distance: float
    max_depth: float
    profile: Profile = field(repr=False)
    #: What the planner changed and the user must hear (a SPEED clamped to the vehicle's top speed).
    warnings: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.commands)

    def __getitem__(self, i: int) -> PlannedAction:
        if i < 0:
            i += len(self.commands)
        if not 0 <= i < len(self.commands):
            raise IndexError(i)
        t0 = self.t_end[i - 1] if i else 0.0
        return PlannedAction(i + 1, self.commands[i], t0, self.t_end[i], self.poses[i])

    def __iter__(self) -> Iterator[PlannedAction]:
        t0 = 0.0
        for i, (cmd, t1, pose) in enumerate(zip(self.commands, self.t_end, self.poses, strict=True)):
            yield PlannedAction(i + 1, cmd, t0, t1, pose)
            t0 = t1

    @property
    def n_actions(self) -> int:
        return len(self.commands)

    @property
    def duration(self) -> float:
        return self.t_end[-1] if self.t_end else 0.0

    @property
    def end_pose(self) -> Pose:
        return self.poses[-1] if self.poses else self.start_pose

    def pose_at(self, t: float) -> Pose:
        """Predicted pose ``t`` seconds after the program start (interpolated mid-action)."""
        i = self.index_at(t)
        if i >= len(self.commands):
            return self.end_pose
        before = self.poses[i - 1] if i else self.start_pose
        t0 = self.t_end[i - 1] if i else 0.0
        dur = self.commands[i].duration
        frac = min(1.0, max(0.0, (t - t0) / dur)) if dur > 0 else 1.0
        return advance(before, self.commands[i], frac)

    def index_at(self, t: float) -> int:
        """Index of the action running at ``t`` (the first whose end is after ``t``)."""
        from bisect import bisect_right

        return bisect_right(self.t_end, t)

    def totals(self) -> dict[str, Any]:
        return {
            "actions": self.n_actions,
            "duration": self.duration,
            "max_depth": self.max_depth,
            "distance": self.distance,
        }


def plan_program(
    program: Program,
    *,
    profile: Profile | None = None,
    macros: Mapping[int, MacroDef] | None = None,
    params: Mapping[str, float] | None = None,
    pose: Pose = ORIGIN,
    source: str | None = None,
    filename: str | None = None,
) -> Plan:
    """Expand ``program`` with the session's ``macros`` and current ``params`` (default: the
    profile's defaults) from ``pose``; check the envelope.

    Raises :class:`~robochat.errors.EnvelopeError` (a limit is broken: it names the offending
    token, the limit and the planned value) or :class:`~robochat.errors.RoboChatSemanticError`
    (unknown action, parameter or macro, recursion). ``source``/``filename`` let the error
    show the offending line. Nothing is performed: a plan is pure.
    """
    profile = profile or default_profile()
    start = dict(params) if params is not None else profile.defaults()
    ex = Expander(profile, macros or {}, start, Pose(*pose), source, filename)
    _refuse_huge(ex, program)
    ex.block(program.body, 0, None)
    return Plan(
        program=program,
        commands=tuple(ex.commands),
        t_end=ex.t_end,
        poses=ex.poses,
        start_pose=Pose(*pose),
        params_before=start,
        params_after=ex.params,
        macros_before=dict(macros or {}),
        macros_after=ex.macros,
        distance=ex.distance,
        max_depth=ex.max_depth,
        profile=profile,
        warnings=tuple(ex.warnings),
    )


def _refuse_huge(ex: Expander, program: Program) -> None:
    """Refuse, before expanding anything, a program expanding past ``max_actions``, at the
    action that would break it (counting takes time in the program's size, not its expansion)."""
    limit = ex.max_actions
    total = ex.expansion.total(program.body)
    if total <= limit:
        return
    seeker = Expansion(dict(ex.macros), ex.params)
    found = seeker.seek(program.body, limit + 1, dict(ex.params), ex.defaults, set())
    assert found is not None  # the program has more than limit actions
    st, site = found
    raise ex.envelope_error(
        f"{st.name} would be action number {limit + 1}; limit max_actions = {limit} "
        f"(the program expands to {total:,} actions)",
        "max_actions", limit + 1, st.pos, st.name, site,
    )  # fmt: skip


def state_after(
    plan: Plan, n_started: int, *, completed: bool | None = None
) -> tuple[dict[str, float], dict[int, MacroDef]]:
    """Parameters and macro table once ``n_started`` actions of ``plan`` have begun: what a
    session keeps when a program stops early (the statements after that point never ran).
    ``completed`` (default: all actions began) says the program ran to its end; when its last
    action began but was cut or failed, the statements after that action never ran.
    Whole statements and loop iterations before that point are skipped, not replayed, so this
    takes time in the program's size however far it expanded."""
    if n_started >= len(plan) if completed is None else completed:
        return dict(plan.params_after), dict(plan.macros_after)
    n_started = min(n_started, len(plan))
    if n_started <= 0:
        return dict(plan.params_before), dict(plan.macros_before)
    macros = dict(plan.macros_before)
    params = dict(plan.params_before)
    Expansion(macros, params).seek(plan.program.body, n_started, params, plan.profile.defaults(), set())
    return params, macros
