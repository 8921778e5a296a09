"""A custom RoboChat backend in 15 lines (see README and docs/interpreter.md).

    robochat run examples/square.rc --backend examples/printing_backend.py:PrintingRobot   # from the repo root
"""

import threading

from robochat.interpreter import Command


class PrintingRobot:
    clock = "real"  # takes real time: the trace is measured

    def __init__(self) -> None:  # touch no hardware here
        self._halt = threading.Event()

    def perform(self, command: Command) -> None:
        print(f"-> {command.name} {command.params} for {command.duration:g} s")
        self._halt.wait(command.duration)  # drive the thrusters here

    def stop(self) -> None:  # from the e-stop's thread: return at once
        self._halt.set()

    def resume(self) -> None:  # before each program
        self._halt.clear()
