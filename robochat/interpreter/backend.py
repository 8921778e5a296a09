"""The robot backend protocol (:func:`load_backend` lives in :mod:`robochat.backends`).

A backend is anything with ``perform(command)`` and ``stop()``. The interpreter calls
``perform`` once per planned action, in order, from the thread that runs the program, and
expects it to return when the action is over (or was cut short). ``stop()`` is called from
*another* thread by the emergency stop (the diver's ESTOP card, SIGINT, an API call) while
``perform`` may be running: it must halt the robot at once, make the running ``perform``
return promptly, and be safe to call more than once.

Optional hooks, used when present:

* ``connect()`` / ``close()``: open and release the hardware (constructors touch none);
* ``resume()``: the interpreter calls it before each program; undo the effect of ``stop()``;
* ``pose`` (a :class:`~robochat.interpreter.model.Pose` or 4-tuple): the measured pose after
  each action, written to the trace instead of the planned one;
* ``perform_partial(command, elapsed)``: in the externally clocked mode
  (:meth:`~robochat.interpreter.session.Session.start`) actions complete when the source's
  clock passes their end, and an e-stop mid-action calls this with the seconds the action
  had run;
* ``clock``: ``"simulated"`` when ``perform`` takes no real time (the trace then uses the
  planned times); anything else, or no attribute, means real time (the trace is measured).

Stop latency is the backend's business: the interpreter calls ``stop()`` within
microseconds of a trigger (see ``benchmarks/interpreter_bench.py``), but a real thruster
controller may need tens of milliseconds to act on it. Document yours.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from robochat.interpreter.model import Command

__all__ = ["Backend"]


@runtime_checkable
class Backend(Protocol):
    """What the interpreter needs from a robot."""

    def perform(self, command: Command) -> None:
        """Carry out one action; return when it is over or :meth:`stop` cut it short."""
        ...

    def stop(self) -> None:
        """Halt now (called from another thread while :meth:`perform` may run)."""
        ...
