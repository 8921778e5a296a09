"""What one action of a program does: its :class:`~robochat.interpreter.model.Command`
(motion, duration, distance, turn, target depth) from the profile's action and the parameter
values it reads, on the kinematic model or with the vehicle's dynamics
(:mod:`robochat.interpreter.dynamics`), the envelope's speed and depth limits checked. The
planner's expansion (:mod:`robochat.interpreter.expand`) asks for each distinct action once.
"""

from __future__ import annotations

from typing import Any

from robochat.errors import EnvelopeError
from robochat.interpreter import dynamics as _dyn
from robochat.interpreter.limits import exceeds
from robochat.interpreter.model import Command
from robochat.language.nodes import Action, Pos
from robochat.language.profile import ActionSpec, Profile

__all__ = ["ActionCommands", "located", "where"]

_SPEED_MOTIONS = frozenset({"forward", "backward", "ascend", "descend"})


def located(
    pos: Pos, token: str, site: tuple[Pos, str] | None, source: str | None, filename: str | None
) -> dict[str, Any]:
    """Where a planning error points: the token at ``pos`` of ``source`` (``filename``), or,
    inside a macro defined by an earlier program (``site``), the RUN that ran it."""
    if site is not None:  # inside a macro defined by an earlier program: point at the RUN
        pos, token = site
    return {
        "token": token,
        "index": pos.index,
        "line": pos.line,
        "column": pos.column,
        "source": source,
        "filename": filename,
    }


class ActionCommands:
    """Makes the command of an action for one expansion of ``source`` (``filename``):
    ``warnings`` gets what the dynamics clamp, and ``set_at`` says where each parameter was last
    set (for messages); both are the expansion's own, shared."""

    def __init__(
        self, profile: Profile, warnings: list[str], set_at: dict[str, Pos], source: str | None, filename: str | None
    ) -> None:
        self.env = profile.envelope
        self.dynamics = profile.dynamics
        self.defaults = profile.default_values
        self.warnings = warnings
        self.set_at = set_at
        self.source = source
        self.filename = filename

    def envelope_error(
        self, msg: str, limit: str, value: float, pos: Pos, token: str, site: tuple[Pos, str] | None
    ) -> EnvelopeError:
        """The error of a limit broken at ``pos`` (or inside the macro a RUN at ``site`` ran)."""
        inside = f" (inside {site[1]})" if site is not None else ""
        return EnvelopeError(
            msg + inside, limit=limit, value=value, **located(pos, token, site, self.source, self.filename)
        )

    def _param(self, spec: ActionSpec, values: tuple[float, ...], name: str) -> float:
        if name in spec.reads:
            return values[spec.reads.index(name)]
        return self.defaults.get(name, 0.0)

    def command(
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
