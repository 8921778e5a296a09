"""Offline: measuring recognisers on held-out data (``python -m robochat gestures evaluate``).

``scoring`` (one classifier interface, records and summaries), ``protocol`` (the splits),
``evaluate`` (the report) and ``figures`` (its plots).

May import: everything in :mod:`robochat.gestures`, including ``training`` (to train the
recogniser it scores). Nothing in the runtime imports this package.
"""
