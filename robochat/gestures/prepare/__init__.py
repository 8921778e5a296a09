"""Runtime stage 1: an observation becomes a prepared, normalised drawing.

``preprocess`` (what the recogniser calls), ``prepared`` (the frozen result), ``normalise``
(resample, centre, scale) and ``cuts`` (where a drawing may start and end).

May import: the runtime modules at the top of :mod:`robochat.gestures` and :mod:`robochat.errors`;
never ``training``, ``sim``, ``data`` or ``evaluation``.
"""
