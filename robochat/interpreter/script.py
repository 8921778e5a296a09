"""Plan every program of a file in order, as one session would run them.

This is what "runnable" means for a file: each program parses, passes the robot-free checks
with the macros of the programs before it, and its plan stays inside the profile's safety
envelope from the parameters and pose the previous program leaves behind. ``robochat check``,
``plan`` and ``run`` all go through it, so a file ``check`` accepts is one ``run`` accepts.
"""

from __future__ import annotations

import logging

from robochat.interpreter.model import ORIGIN, Pose
from robochat.interpreter.plan import Plan, plan_program
from robochat.language.checker import check_program
from robochat.language.nodes import MacroDef, Script
from robochat.language.profile import Profile, default_profile

__all__ = ["plan_script"]

_log = logging.getLogger(__name__)


def plan_script(
    script: Script,
    *,
    profile: Profile | None = None,
    source: str | None = None,
    filename: str | None = None,
    pose: Pose = ORIGIN,
) -> list[Plan]:
    """The plans of every program of ``script``, each from the state the previous one ends in.

    Raises the first error found, as :func:`~robochat.interpreter.plan_program` does
    (:class:`~robochat.errors.EnvelopeError` for a broken limit, naming the token).
    """
    prof = profile or default_profile()
    macros: dict[int, MacroDef] = {}
    params = prof.defaults()
    plans: list[Plan] = []
    for prog in script.programs:
        check_program(prog, profile=prof, macros=macros, source=source, filename=filename)
        plan = plan_program(
            prog, profile=prof, macros=macros, params=params, pose=pose, source=source, filename=filename
        )
        plans.append(plan)
        _log.info("%sprogram %d planned: %d actions, %.2f s", f"{filename}: " if filename else "", len(plans),
                  len(plan), plan.duration)  # fmt: skip
        macros, params, pose = dict(plan.macros_after), dict(plan.params_after), plan.end_pose
    return plans
