"""Robot backends and how ``--backend`` finds them.

* :func:`load_backend`: ``sim`` | ``mavlink`` | an installed entry point (group
  ``robochat.backends``) | ``path/to/file.py:Class`` | ``module:Class``; see
  :mod:`robochat.backends.loader`.
* :mod:`robochat.backends.mavlink`: ArduSub (BlueROV2) over MAVLink (the ``robochat[mavlink]``
  extra); :mod:`robochat.backends.mavlink_sim`: a MAVLink vehicle simulator for its tests.
* The simulated robot stays :class:`robochat.interpreter.SimRobot` (built-in name ``sim``).

This package imports nothing of the interpreter at import time, so the interpreter can use
the loader without a cycle.

May import: :mod:`robochat.interpreter` (the ``Backend`` protocol, ``SimRobot``), :mod:`robochat.language`
(profiles) and the shared root modules; never the gestures, vision or the live layer.
"""

from robochat.backends import loader as _loader
from robochat.backends.loader import *  # noqa: F403 - the loader's public names are the package's

__all__ = list(_loader.__all__)
