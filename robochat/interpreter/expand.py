"""The planner's expansion: statements to commands, times and predicted poses, with the
safety envelope checked on every action (see :mod:`robochat.interpreter.plan` for the
semantics and the durations each motion gets).

Limits are compared with a stated tolerance, :data:`TOLERANCE` (one part in 10^9 of the
limit): the planned values are sums of floats, and ``0.1`` added 400 times is a little over
40. A value is over its limit when it exceeds it by more than that; no depth a robot can
reach, nor any time, differs by so little.
"""

from __future__ import annotations

from array import array
from collections.abc import Iterator, Mapping, Sequence
from operator import itemgetter
from typing import Any, overload

from robochat.errors import EnvelopeError, RoboChatSemanticError
from robochat.interpreter import dynamics as _dyn
from robochat.interpreter.expansion import Expansion
from robochat.interpreter.model import Command, Pose, advance, cos_sin
from robochat.language.nodes import Action, MacroDef, Pos, Repeat, Reset, RunMacro, SetParam, Stmt
from robochat.language.profile import ActionSpec, Profile

__all__ = ["TOLERANCE", "Expander", "Poses", "exceeds", "where"]

TOLERANCE = 1e-9
_SPEED_MOTIONS = frozenset({"forward", "backward", "ascend", "descend"})


def _allowed(limit: float) -> float:
    return limit + TOLERANCE * max(1.0, abs(limit))


def exceeds(value: float, limit: float) -> bool:
    """Whether a planned ``value`` breaks ``limit`` (beyond the tolerance)."""
    return value > _allowed(limit)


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
        self.defaults = profile.defaults()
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
        self.limit_depth = _allowed(self.env.max_depth)
        self.limit_time = _allowed(self.max_time)
        self._append_cmd = self.commands.append
        self._append_t = self.t_end.append
        self._append_pose = self.poses.append
        self.expansion = Expansion(self.macros, self.params)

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

    def envelope_error(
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
            cmd = self._command(spec, values, pose[2], st, site)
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

    def _param(self, spec: ActionSpec, values: tuple[float, ...], name: str) -> float:
        if name in spec.reads:
            return values[spec.reads.index(name)]
        return self.defaults.get(name, 0.0)

    def _command(
        self, spec: ActionSpec, values: tuple[float, ...], depth: float, st: Action, site: tuple[Pos, str] | None
    ) -> Command:
        params = {r.lower(): float(v) for r, v in zip(spec.reads, values, strict=True)}
        if self.dynamics is not None:
            return self._dynamic(spec, values, params, depth, st, site)
        motion = spec.motion
        env = self.env
        dur = self._param(spec, values, "DURATION") if "DURATION" in spec.reads else 0.0
        kw: dict[str, Any] = {}
        if motion in _SPEED_MOTIONS:
            speed = self._param(spec, values, "SPEED")
            dur = self._param(spec, values, "DURATION")
            if exceeds(speed, env.max_speed):
                raise self._speed_error(st.name, speed, env.max_speed, "max_speed", st, site)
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
            target = self._target(spec, values, st, site)
            dur = abs(target - depth) / env.vertical_speed if env.vertical_speed > 0 else 0.0
            kw["target_depth"] = target
        elif motion == "hover":
            dur = self._param(spec, values, "DURATION")
        return Command(spec.name, motion, params, float(dur), **kw)


    def _target(self, spec: ActionSpec, values: tuple[float, ...], st: Action, site: tuple[Pos, str] | None) -> float:
        """The depth a goto_depth (DEPTH) or surface (0) goes to, within the envelope."""
        target = self._param(spec, values, "DEPTH") if spec.motion == "goto_depth" else 0.0
        if exceeds(target, self.env.max_depth):
            raise self.envelope_error(
                f"{st.name} to {target:g} m; limit max_depth = {self.env.max_depth:g} m",
                "max_depth", target, st.pos, st.name, site,
            )  # fmt: skip
        return target

    def _speed_error(self, name: str, speed: float, limit: float, key: str, st: Action,
                     site: tuple[Pos, str] | None) -> EnvelopeError:  # fmt: skip
        where_ = self.set_at.get("SPEED")
        set_at = f" (SPEED set at {where(where_)})" if where_ is not None else ""
        what = f"beyond the vehicle's top speed ({key} = {limit:g} m/s)" if key.startswith("dynamics") else (
            f"limit {key} = {limit:g} m/s")  # fmt: skip
        return self.envelope_error(
            f"{name} would move at {speed:g} m/s{set_at}; {what}",
            key.rsplit(".", 1)[-1], speed, st.pos, name, site,
        )  # fmt: skip

    def _dynamic(
        self,
        spec: ActionSpec,
        values: tuple[float, ...],
        params: dict[str, float],
        depth: float,
        st: Action,
        site: tuple[Pos, str] | None,
    ) -> Command:
        """The command of one action on a vehicle with dynamics (see :mod:`robochat.interpreter.dynamics`)."""
        dyn, env, motion = self.dynamics, self.env, spec.motion
        assert dyn is not None
        dur = self._param(spec, values, "DURATION") if "DURATION" in spec.reads else 0.0
        if motion in _SPEED_MOTIONS:
            speed = self._param(spec, values, "SPEED")
            dur = self._param(spec, values, "DURATION")
            vertical = motion in ("ascend", "descend")
            top, key = (dyn.vertical_top_speed, "dynamics.vertical_top_speed") if vertical else (
                dyn.top_speed, "dynamics.top_speed")  # fmt: skip
            v = speed
            if exceeds(speed, top):
                if dyn.over_limit == "refuse":
                    raise self._speed_error(st.name, speed, top, key, st, site)
                v = top
                self.warnings.append(
                    f"{st.name} at {speed:g} m/s is beyond the vehicle's top speed ({key} = {top:g} m/s): "
                    f"clamped to {top:g} m/s over the same {speed * dur:g} m"
                    + (f" (at {where(self.set_at['SPEED'])})" if "SPEED" in self.set_at else "")
                )
            if exceeds(v, env.max_speed):
                raise self._speed_error(st.name, speed, env.max_speed, "max_speed", st, site)
            reach = speed * dur
            drive = reach / v if v > 0 else 0.0
            if vertical:
                signed = -reach if motion == "ascend" else reach
                change = max(0.0, depth + signed) - depth
                return Command(spec.name, motion, params, _dyn.depth_time(change, v, dyn), vertical=signed,
                               command_time=drive, command_distance=signed)  # fmt: skip
            signed = reach if motion == "forward" else -reach
            return Command(spec.name, motion, params, _dyn.move_time(reach, v, dyn),
                           distance=_dyn.move_covered(signed, dyn), command_time=drive,
                           command_distance=signed)  # fmt: skip
        if motion in ("turn_left", "turn_right"):
            angle = self._param(spec, values, "ANGLE")
            turn = angle if motion == "turn_left" else -angle
            return Command(spec.name, motion, params, _dyn.turn_time(angle, dyn), turn=turn, command_time=dur)
        if motion in ("goto_depth", "surface"):
            target = self._target(spec, values, st, site)
            change = target - depth
            drive = abs(change) / env.vertical_speed
            speed = dyn.surface_speed if motion == "surface" else env.vertical_speed
            return Command(spec.name, motion, params, _dyn.depth_time(change, speed, dyn), target_depth=target,
                           command_time=drive)  # fmt: skip
        if motion == "hover":
            dur = self._param(spec, values, "DURATION")
        return Command(spec.name, motion, params, float(dur))


def where(pos: Pos) -> str:
    """``line:column`` for text, ``token N`` for a token stream."""
    if pos.line is not None and pos.column is not None:
        return f"{pos.line}:{pos.column}"
    return f"token {pos.index + 1}"
