"""RoboChat: program an underwater robot with fiducial cards and gestures.

Four parts, each usable alone: :mod:`robochat.language`, :mod:`robochat.interpreter`,
:mod:`robochat.gestures` and :mod:`robochat.vision`.
"""

from robochat.errors import RoboChatError

__all__ = ["RoboChatError", "__version__"]
__version__ = "0.1.0"
