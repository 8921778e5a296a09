"""Regenerate the shipped default database ``gestures/default_db.json``.

    python -m robochat.gestures.train_default [--out gestures/default_db.json] [--per-gesture K]

Deterministic: the simulated divers of :mod:`robochat.gestures.simulate` (6 divers, 10
samples per gesture, 5 non-gestures each, seed 0) are written to a temporary folder and
trained with :func:`robochat.gestures.train.train_database` and the default (fast) config.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from robochat.gestures.config import ICPConfig
from robochat.gestures.database import GestureDatabase
from robochat.gestures.observation import iter_dataset
from robochat.gestures.train import train_database

__all__ = ["DEFAULT_DB_SETTINGS", "build_default", "main"]

DEFAULT_DB_SETTINGS: dict[str, int] = {"users": 6, "samples_per_gesture": 10, "noise_per_user": 5, "seed": 0}
GESTURE_ORDER = ("triangle", "square", "hourglass", "half_arrow", "two", "five")


def build_default(*, per_gesture: int = 2, config: ICPConfig | None = None) -> GestureDatabase:
    """Train the default database from freshly simulated divers (same result every run)."""
    from robochat.gestures import simulate

    with tempfile.TemporaryDirectory() as tmp:
        simulate.generate_dataset(tmp, **DEFAULT_DB_SETTINGS)
        samples = list(iter_dataset(tmp))
        order = {g: i for i, g in enumerate(GESTURE_ORDER)}
        samples.sort(key=lambda s: (order.get(s.gesture, len(order)), s.user, s.path.name))
        return train_database(
            samples,
            per_gesture=per_gesture,
            config=config,
            meta={"trained_from": "robochat.gestures.simulate", "simulation": DEFAULT_DB_SETTINGS},
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[2] / "gestures" / "default_db.json"))
    ap.add_argument("--per-gesture", type=int, default=2)
    args = ap.parse_args(argv)
    db = build_default(per_gesture=args.per_gesture)
    db.save(args.out)
    print(
        f"wrote {args.out}: {len(db.references)} references, threshold {db.threshold:.5f}, handed {sorted(db.handed)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
