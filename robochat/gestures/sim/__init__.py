"""Offline: simulated divers drawing the gestures, for training and evaluation.

``simulate`` (a diver's drawing, :func:`~robochat.gestures.sim.simulate.generate_dataset`),
``noise`` (non-gestures), ``motion`` and ``divers`` (hand motion, diver styles) and ``families``
with ``family_traits`` (held-out simulator families).

May import: the runtime modules at the top of :mod:`robochat.gestures`; never ``training`` or
``evaluation``. Nothing in the runtime imports this package.
"""
