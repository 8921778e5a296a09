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
"""

from __future__ import annotations

from array import array
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from operator import itemgetter
from typing import Any, overload

from robochat.errors import EnvelopeError, RoboChatSemanticError
from robochat.interpreter.model import ORIGIN, Command, Pose, _cos_sin, advance
from robochat.language.nodes import (
    Action,
    MacroDef,
    Pos,
    Program,
    Repeat,
    Reset,
    RunMacro,
    SetParam,
    Stmt,
)
from robochat.language.profile import ActionSpec, Profile, default_profile

__all__ = ["Plan", "PlannedAction", "plan_program", "state_after"]

_SPEED_MOTIONS = frozenset({"forward", "backward", "ascend", "descend"})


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


class Poses(Sequence[Pose]):
    """The predicted poses of a plan, stored as four float arrays (a 100,000-action plan
    would otherwise hold 100,000 tuples for the garbage collector to scan)."""

    __slots__ = ("x", "y", "depth", "heading")

    def __init__(self) -> None:
        self.x, self.y, self.depth, self.heading = array("d"), array("d"), array("d"), array("d")

    def __len__(self) -> int:
        return len(self.x)

    @overload
    def __getitem__(self, i: int) -> Pose: ...
    @overload
    def __getitem__(self, i: slice) -> list[Pose]: ...
    def __getitem__(self, i: int | slice) -> Pose | list[Pose]:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self.x)))]
        return Pose(self.x[i], self.y[i], self.depth[i], self.heading[i])

    def __iter__(self) -> Iterator[Pose]:
        return map(Pose, self.x, self.y, self.depth, self.heading)

    def append(self, p: tuple[float, float, float, float]) -> None:
        self.x.append(p[0])
        self.y.append(p[1])
        self.depth.append(p[2])
        self.heading.append(p[3])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Poses) and all(
            getattr(self, k) == getattr(other, k) for k in self.__slots__
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<Poses: {len(self)}>"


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


class _Cut(Exception):
    """Internal: expansion reached the requested action count (see ``stop_after``)."""


class _Expander:
    def __init__(
        self,
        profile: Profile,
        macros: Mapping[int, MacroDef],
        params: Mapping[str, float],
        pose: Pose,
        source: str | None,
        filename: str | None,
        stop_after: int | None,
    ) -> None:
        self.profile = profile
        self.env = profile.envelope
        self.defaults = profile.defaults()
        self.macros = dict(macros)
        self.params = dict(params)
        self.pose = pose
        self.source = source
        self.filename = filename
        self.stop_after = stop_after
        self.commands: list[Command] = []
        self.t_end = array("d")
        self.poses = Poses()
        self.t = 0.0
        self.distance = 0.0
        self.max_depth = pose.depth
        self.set_at: dict[str, Pos] = {}
        self._active: list[int] = []  # macros being expanded, to catch recursion
        self._here: set[int] = set()  # macros whose definition comes from this program
        self._cache: dict[tuple[object, ...], Command] = {}
        self._infos: dict[str, tuple[ActionSpec, Any, bool]] = {}
        self.n = 0
        self._version = 0  # bumped by every MACRO definition
        self._volatile = 0  # count of depth-dependent actions expanded
        self._memo: dict[tuple[object, ...], tuple[list[Command], dict[str, float]]] = {}
        self.max_actions = self.env.max_actions
        self.max_time = self.env.max_mission_time
        self._append_cmd = self.commands.append
        self._append_t = self.t_end.append
        self._append_pose = self.poses.append

    # -- errors -------------------------------------------------------------------------
    def _where(self, pos: Pos, token: str, site: tuple[Pos, str] | None) -> dict[str, Any]:
        if site is not None:  # inside a macro defined by an earlier program: point at the RUN
            pos, token = site
        return {
            "token": token,
            "index": pos.index,
            "line": pos.line,
            "column": pos.column,
            "source": self.source,
            "filename": self.filename,
        }

    def _envelope(
        self, msg: str, limit: str, value: float, pos: Pos, token: str, site: tuple[Pos, str] | None
    ) -> EnvelopeError:
        inside = f" (inside {site[1]})" if site is not None else ""
        return EnvelopeError(msg + inside, limit=limit, value=value, **self._where(pos, token, site))

    def _semantic(self, msg: str, pos: Pos, token: str, site: tuple[Pos, str] | None) -> RoboChatSemanticError:
        return RoboChatSemanticError(msg, **self._where(pos, token, site))

    # -- expansion ----------------------------------------------------------------------
    def block(self, body: tuple[Stmt, ...], depth: int, site: tuple[Pos, str] | None) -> None:
        for st in body:
            if type(st) is Action:
                self.action(st, site)
            elif type(st) is SetParam:
                if st.param not in self.params:
                    raise self._semantic(f"unknown parameter {st.param}", st.param_pos, st.param, site)
                self.params[st.param] = float(st.value)
                self.set_at[st.param] = st.param_pos
            elif type(st) is Repeat:
                if depth + 1 > self.env.max_nesting:
                    raise self._envelope(
                        f"REPEAT nested {depth + 1} deep; limit max_nesting = {self.env.max_nesting}",
                        "max_nesting", depth + 1, st.keyword_pos, "REPEAT", site,
                    )  # fmt: skip
                self.repeat(st, depth, site)
            elif type(st) is RunMacro:
                self.run_macro(st, depth, site)
            elif type(st) is MacroDef:
                self.macros[st.number] = st
                self._here.add(st.number)
                self._version += 1
            elif type(st) is Reset:
                self.params = dict(self.defaults)
                self.set_at.clear()
            else:  # pragma: no cover - the AST has no other node
                raise TypeError(f"not a RoboChat statement: {st!r}")

    def repeat(self, st: Repeat, depth: int, site: tuple[Pos, str] | None) -> None:
        # Parameters only take literal values, so loop iterations soon start from a state seen
        # before; an iteration from a known state (same macros, no depth-dependent action)
        # yields the same commands, and only the poses need integrating again.
        memo = self.stop_after is None
        for _ in range(st.count):
            key = (id(st), self._version, tuple(self.params.values()))
            seen = self._memo.get(key) if memo else None
            if seen is not None and self._replay(*seen):
                continue
            start, volatile = self.n, self._volatile
            self.block(st.body, depth + 1, site)
            if memo and volatile == self._volatile and self._version == key[1]:
                self._memo[key] = (self.commands[start:], dict(self.params))

    def _replay(self, cmds: list[Command], params_after: dict[str, float]) -> bool:
        """Append ``cmds`` again; False (nothing changed) if they would break a limit, so the
        caller expands the statements one by one and raises at the right token."""
        if self.n + len(cmds) > self.max_actions:
            return False
        t, max_d, dist = self.t, self.max_depth, self.distance
        x, y, d, h = self.pose
        limit_d = self.env.max_depth
        px, py, pd, ph = array("d"), array("d"), array("d"), array("d")
        ax, ay, ad, ah = px.append, py.append, pd.append, ph.append
        # advance() inlined, the same float operations in the same order, so a replayed
        # iteration predicts exactly what the simulator will integrate.
        for cmd in cmds:
            d0 = d
            if cmd.distance:
                c, sn = _cos_sin(h)
                x += cmd.distance * c
                y += cmd.distance * sn
                dist += abs(cmd.distance)
            if cmd.turn:
                h = (h + cmd.turn) % 360.0
                if h == 360.0:
                    h = 0.0
            if cmd.target_depth is not None:
                d = cmd.target_depth
            elif cmd.vertical:
                d = max(0.0, d + cmd.vertical)
            if d != d0:
                dist += abs(d - d0)
                if d > max_d:
                    if d > limit_d:
                        return False
                    max_d = d
            t += cmd.duration
            ax(x)
            ay(y)
            ad(d)
            ah(h)
        if t > self.max_time:
            return False
        self.commands.extend(cmds)
        ts = self.t_end
        t_run = self.t
        for cmd in cmds:  # the same running sum as the loop above
            t_run += cmd.duration
            ts.append(t_run)
        p = self.poses
        p.x.extend(px)
        p.y.extend(py)
        p.depth.extend(pd)
        p.heading.extend(ph)
        self.t, self.pose, self.max_depth, self.distance = t, Pose(x, y, d, h), max_d, dist
        self.n += len(cmds)
        self.params = dict(params_after)
        return True

    def run_macro(self, st: RunMacro, depth: int, site: tuple[Pos, str] | None) -> None:
        token = f"{st.number} RUN"
        macro = self.macros.get(st.number)
        if macro is None:
            raise self._semantic(f"macro {st.number} is not defined", st.keyword_pos, token, site)
        if st.number in self._active:
            chain = " -> ".join(str(n) for n in [*self._active, st.number])
            raise self._semantic(f"macro {st.number} calls itself ({chain})", st.keyword_pos, token, site)
        if depth + 1 > self.env.max_nesting:
            raise self._envelope(
                f"RUN nested {depth + 1} deep; limit max_nesting = {self.env.max_nesting}",
                "max_nesting", depth + 1, st.keyword_pos, token, site,
            )  # fmt: skip
        inner = site
        if inner is None and st.number not in self._here:
            inner = (st.keyword_pos, token)
        self._active.append(st.number)
        try:
            self.block(macro.body, depth + 1, inner)
        finally:
            self._active.pop()

    def _info(self, st: Action, site: tuple[Pos, str] | None) -> tuple[ActionSpec, Any, bool]:
        spec = self.profile.actions.get(st.name)
        if spec is None:
            raise self._semantic(f"unknown action {st.name}", st.pos, st.name, site)
        reads = spec.reads
        if not reads:
            get: Any = lambda p: ()  # noqa: E731
        elif len(reads) == 1:
            one = reads[0]
            get = lambda p: (p[one],)  # noqa: E731
        else:
            get = itemgetter(*reads)
        info = (spec, get, spec.motion in ("goto_depth", "surface"))
        self._infos[st.name] = info
        return info

    def action(self, st: Action, site: tuple[Pos, str] | None) -> None:
        # The hot path of planning: keep it to dictionary look-ups and float arithmetic.
        info = self._infos.get(st.name)
        if info is None:
            info = self._info(st, site)
        spec, get, depth_motion = info
        if depth_motion:  # its command depends on the depth it starts from: no replay
            self._volatile += 1
        n = self.n + 1
        if n > self.max_actions:
            raise self._envelope(
                f"{st.name} would be action number {n}; limit max_actions = {self.max_actions}",
                "max_actions", n, st.pos, st.name, site,
            )  # fmt: skip
        values = get(self.params)
        pose = self.pose
        key = (st.name, values, pose[2]) if depth_motion else (st.name, values)
        cmd = self._cache.get(key)
        if cmd is None:
            cmd = self._command(spec, values, pose[2], st, site)
            self._cache[key] = cmd
        new = advance(pose, cmd)
        if new[2] > self.max_depth:
            self.max_depth = new[2]
            if new[2] > self.env.max_depth:
                raise self._envelope(
                    f"{st.name} would take the robot to {new[2]:g} m deep; "
                    f"limit max_depth = {self.env.max_depth:g} m",
                    "max_depth", new[2], st.pos, st.name, site,
                )  # fmt: skip
        self.t += cmd.duration
        if self.t > self.max_time:
            raise self._envelope(
                f"{st.name} would end at {self.t:g} s; limit max_mission_time = {self.max_time:g} s",
                "max_mission_time", self.t, st.pos, st.name, site,
            )  # fmt: skip
        if cmd.distance:
            self.distance += abs(cmd.distance)
        if new[2] != pose[2]:
            self.distance += abs(new[2] - pose[2])
        self.pose = new
        self.n = n
        self._append_cmd(cmd)
        self._append_t(self.t)
        self._append_pose(new)
        if n == self.stop_after:
            raise _Cut

    def _param(self, spec: ActionSpec, values: tuple[float, ...], name: str) -> float:
        if name in spec.reads:
            return values[spec.reads.index(name)]
        return self.defaults.get(name, 0.0)

    def _command(
        self, spec: ActionSpec, values: tuple[float, ...], depth: float, st: Action, site: tuple[Pos, str] | None
    ) -> Command:
        params = {r.lower(): float(v) for r, v in zip(spec.reads, values, strict=True)}
        motion = spec.motion
        env = self.env
        dur = self._param(spec, values, "DURATION") if "DURATION" in spec.reads else 0.0
        kw: dict[str, Any] = {}
        if motion in _SPEED_MOTIONS:
            speed = self._param(spec, values, "SPEED")
            dur = self._param(spec, values, "DURATION")
            if speed > env.max_speed:
                where = self.set_at.get("SPEED")
                set_at = f" (SPEED set at {_fmt(where)})" if where is not None else ""
                raise self._envelope(
                    f"{st.name} would move at {speed:g} m/s{set_at}; limit max_speed = {env.max_speed:g} m/s",
                    "max_speed", speed, st.pos, st.name, site,
                )  # fmt: skip
            signed = speed * dur
            if motion == "forward":
                kw["distance"] = signed
            elif motion == "backward":
                kw["distance"] = -signed
            elif motion == "ascend":
                kw["vertical"] = -signed
            else:
                kw["vertical"] = signed
        elif motion in ("turn_left", "turn_right"):
            angle = self._param(spec, values, "ANGLE")
            dur = self._param(spec, values, "DURATION")
            if dur <= 0.0:
                dur = angle / env.turn_rate if env.turn_rate > 0 else 0.0
            kw["turn"] = angle if motion == "turn_left" else -angle
        elif motion in ("goto_depth", "surface"):
            target = self._param(spec, values, "DEPTH") if motion == "goto_depth" else 0.0
            if target > env.max_depth:
                raise self._envelope(
                    f"{st.name} to {target:g} m; limit max_depth = {env.max_depth:g} m",
                    "max_depth", target, st.pos, st.name, site,
                )  # fmt: skip
            dur = abs(target - depth) / env.vertical_speed if env.vertical_speed > 0 else 0.0
            kw["target_depth"] = target
        elif motion == "hover":
            dur = self._param(spec, values, "DURATION")
        return Command(spec.name, motion, params, float(dur), **kw)


def _fmt(pos: Pos) -> str:
    if pos.line is not None and pos.column is not None:
        return f"{pos.line}:{pos.column}"
    return f"token {pos.index + 1}"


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
    ex = _Expander(profile, macros or {}, start, Pose(*pose), source, filename, None)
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
    )


def state_after(plan: Plan, n_started: int) -> tuple[dict[str, float], dict[int, MacroDef]]:
    """Parameters and macro table once ``n_started`` actions of ``plan`` have begun: what a
    session keeps when a program stops early (the statements after that point never ran)."""
    if n_started >= len(plan):
        return dict(plan.params_after), dict(plan.macros_after)
    if n_started <= 0:
        return dict(plan.params_before), dict(plan.macros_before)
    ex = _Expander(plan.profile, plan.macros_before, plan.params_before, plan.start_pose, None, None, n_started)
    try:
        ex.block(plan.program.body, 0, None)
    except _Cut:
        pass
    return ex.params, ex.macros
