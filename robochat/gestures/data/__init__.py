"""Offline: importers of public gesture datasets ($1 pen logs, 3DTCGS mid-air) into RoboChat's CSV.

May import: the runtime modules at the top of :mod:`robochat.gestures` and :mod:`robochat.errors`.
Nothing in the runtime imports this package.
"""
