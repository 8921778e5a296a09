"""The planner's expansion: statements to commands, times and predicted poses, with the
safety envelope checked on every action (see :mod:`robochat.interpreter.plan` for the
semantics and the durations each motion gets). Each action's command, with its speed and depth
limits, is made by :mod:`robochat.interpreter.commands`; limits are compared with the stated
tolerance of :mod:`robochat.interpreter.limits`.
"""

from __future__ import annotations

from array import array
from collections.abc import Iterator, Mapping, Sequence
from operator import itemgetter
from typing import Any, overload

from robochat.errors import EnvelopeError, RoboChatSemanticError
from robochat.interpreter.commands import ActionCommands, located, where
from robochat.interpreter.expansion import Expansion
from robochat.interpreter.limits import TOLERANCE, allowed, exceeds
from robochat.interpreter.model import Command, Pose, advance, cos_sin
from robochat.language.nodes import Action, MacroDef, Pos, Repeat, Reset, RunMacro, SetParam, Stmt
from robochat.language.profile import ActionSpec, Profile

__all__ = ["TOLERANCE", "Expander", "Poses", "exceeds", "where"]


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
        return isinstance(other, Poses) and all(getattr(self, k) == getattr(other, k) for k in self.__slots__)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<Poses: {len(self)}>"


class Expander:
    """Expands one program into commands, times and poses, checking the envelope as it goes."""

    def __init__(
        self,
        profile: Profile,
        macros: Mapping[int, MacroDef],
        params: Mapping[str, float],
        pose: Pose,
        source: str | None,
        filename: str | None,
    ) -> None:
        self.profile = profile
        self.env = profile.envelope
        self.dynamics = profile.dynamics
        self.warnings: list[str] = []
        self.defaults = profile.default_values
        self.macros = dict(macros)
        self.params = dict(params)
        self.pose = pose
        self.source = source
        self.filename = filename
        self.commands: list[Command] = []
        self.t_end = array("d")
        self.poses = Poses()
        self.t = 0.0
        self.distance = 0.0
        self.max_depth = pose.depth
        self.set_at: dict[str, Pos] = {}
        self._active: list[int] = []  # macros being expanded, to catch recursion
        self.here: set[int] = set()  # macros whose definition comes from this program
        self._cache: dict[tuple[object, ...], Command] = {}
        self._infos: dict[str, tuple[ActionSpec, Any, bool]] = {}
        self.n = 0
        self._version = 0  # bumped by every MACRO definition
        self._volatile = 0  # count of depth-dependent actions expanded
        self._memo: dict[tuple[object, ...], tuple[list[Command], dict[str, float]]] = {}
        self.max_actions = self.env.max_actions
        self.max_time = self.env.max_mission_time
        # Limits are compared as the user reads them: 400 descents of 0.1 m reach 40 m, not
        # the 40.000000000000X m that summing floats gives (see TOLERANCE).
        self.limit_depth = allowed(self.env.max_depth)
        self.limit_time = allowed(self.max_time)
        self._append_cmd = self.commands.append
        self._append_t = self.t_end.append
        self._append_pose = self.poses.append
        self.expansion = Expansion(self.macros, self.params)
        # Shares the warnings and set_at, and holds nothing of this expander (no reference cycle:
        # a plan's expander is freed as soon as planning returns).
        self._make = ActionCommands(profile, self.warnings, self.set_at, source, filename)

    # -- errors -------------------------------------------------------------------------
    def _where(self, pos: Pos, token: str, site: tuple[Pos, str] | None) -> dict[str, Any]:
        return located(pos, token, site, self.source, self.filename)

    def envelope_error(
        self, msg: str, limit: str, value: float, pos: Pos, token: str, site: tuple[Pos, str] | None
    ) -> EnvelopeError:
        return self._make.envelope_error(msg, limit, value, pos, token, site)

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
                    raise self.envelope_error(
                        f"REPEAT nested {depth + 1} deep; limit max_nesting = {self.env.max_nesting}",
                        "max_nesting", depth + 1, st.keyword_pos, "REPEAT", site,
                    )  # fmt: skip
                if not self._skip(st, depth):
                    self.repeat(st, depth, site)
            elif type(st) is RunMacro:
                if not self._skip(st, depth):
                    self.run_macro(st, depth, site)
            elif type(st) is MacroDef:
                self.macros[st.number] = st
                self.here.add(st.number)
                self._version += 1
                self.expansion.define()
            elif type(st) is Reset:
                self.params = dict(self.defaults)
                self.set_at.clear()
            else:  # pragma: no cover - the AST has no other node
                raise TypeError(f"not a RoboChat statement: {st!r}")

    def _skip(self, st: Repeat | RunMacro, depth: int) -> bool:
        """Apply at once a block that expands to no action (True), rather than walking it:
        otherwise seven macros each running the one below 30 times, with no action at the
        bottom, would take hours. False when it has actions or expanding it must raise."""
        if self.expansion.count(st):
            return False
        eff = self.expansion.effect(st)
        if eff is None or depth + eff.nest > self.env.max_nesting:
            return False
        if eff.reset:
            self.params = dict(self.defaults)
            self.set_at.clear()
        for name, (value, pos) in eff.assigns.items():
            self.params[name] = value
            self.set_at[name] = pos
        return True

    def repeat(self, st: Repeat, depth: int, site: tuple[Pos, str] | None) -> None:
        # Parameters only take literal values, so loop iterations soon start from a state seen
        # before; an iteration from a known state (same macros, no depth-dependent action)
        # yields the same commands, and only the poses need integrating again.
        for _ in range(st.count):
            key = (id(st), self._version, tuple(self.params.values()))
            seen = self._memo.get(key)
            if seen is not None and self._replay(*seen):
                continue
            start, volatile = self.n, self._volatile
            self.block(st.body, depth + 1, site)
            if volatile == self._volatile and self._version == key[1]:
                self._memo[key] = (self.commands[start:], dict(self.params))

    def _replay(self, cmds: list[Command], params_after: dict[str, float]) -> bool:
        """Append ``cmds`` again; False (nothing changed) if they would break a limit, so the
        caller expands the statements one by one and raises at the right token."""
        if self.n + len(cmds) > self.max_actions:
            return False
        t, max_d, dist = self.t, self.max_depth, self.distance
        x, y, d, h = self.pose
        limit_d = self.limit_depth
        px, py, pd, ph = array("d"), array("d"), array("d"), array("d")
        ax, ay, ad, ah = px.append, py.append, pd.append, ph.append
        # advance() inlined, the same float operations in the same order, so a replayed
        # iteration predicts exactly what the simulator will integrate.
        for cmd in cmds:
            d0 = d
            if cmd.distance:
                c, sn = cos_sin(h)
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
        if t > self.limit_time:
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
            raise self.envelope_error(
                f"RUN nested {depth + 1} deep; limit max_nesting = {self.env.max_nesting}",
                "max_nesting", depth + 1, st.keyword_pos, token, site,
            )  # fmt: skip
        inner = site
        if inner is None and st.number not in self.here:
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
        # With dynamics a vertical move's time depends on where it starts (the surface stops it).
        depth_motions = ("goto_depth", "surface", "ascend", "descend") if self.dynamics else ("goto_depth", "surface")
        info = (spec, get, spec.motion in depth_motions)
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
            raise self.envelope_error(
                f"{st.name} would be action number {n}; limit max_actions = {self.max_actions}",
                "max_actions", n, st.pos, st.name, site,
            )  # fmt: skip
        values = get(self.params)
        pose = self.pose
        key = (st.name, values, pose[2]) if depth_motion else (st.name, values)
        cmd = self._cache.get(key)
        if cmd is None:
            cmd = self._make.command(spec, values, pose[2], st, site)
            self._cache[key] = cmd
        new = advance(pose, cmd)
        if new[2] > self.max_depth:
            self.max_depth = new[2]
            if new[2] > self.limit_depth:
                raise self.envelope_error(
                    f"{st.name} would take the robot to {new[2]:g} m deep; "
                    f"limit max_depth = {self.env.max_depth:g} m",
                    "max_depth", new[2], st.pos, st.name, site,
                )  # fmt: skip
        self.t += cmd.duration
        if self.t > self.limit_time:
            raise self.envelope_error(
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
