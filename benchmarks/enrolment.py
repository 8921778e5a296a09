"""Enrolment (issue 11 item 2), user-dependent protocol, on divers the base database never saw.

    python benchmarks/enrolment.py [--db BASE.json] [--per-gesture 2] [--trials 3] [--write]

For each held-out diver and trial: enrol ``--per-gesture`` random samples of each gesture
(``robochat.gestures.training.enrol.enrol``) into the base database (the shipped one by default), then
recognise the diver's other gesture samples and their non-gestures with the base and with the
enrolled database. Divers: the test families of ``robochat.gestures.sim.families`` (seed 1, never
used in training), the old simulator's divers of seed 1, and the $1 subjects s05-s06 (their
triangles and rectangles enrolled; their 14 other classes are the non-gestures).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, write_section  # noqa: E402

from robochat.errors import SourceError  # noqa: E402
from robochat.gestures import Recognizer, default_database  # noqa: E402
from robochat.gestures.database import GestureDatabase  # noqa: E402
from robochat.gestures.observation import Sample  # noqa: E402
from robochat.gestures.sim.families import TEST_FAMILIES, family_samples  # noqa: E402
from robochat.gestures.training.enrol import enrol  # noqa: E402


def held_out_divers(pen: bool = True) -> dict[str, tuple[str, list[Sample]]]:
    """``{user: (population, samples)}`` of divers and people no training ever used."""
    import tempfile

    from robochat.gestures.observation import iter_dataset
    from robochat.gestures.sim.simulate import generate_dataset

    by: dict[str, tuple[str, list[Sample]]] = {}
    for s in family_samples(TEST_FAMILIES, divers=2, per_gesture=8, noise=8, seed=1):
        by.setdefault(s.user, ("families", []))[1].append(s)
    with tempfile.TemporaryDirectory() as tmp:
        generate_dataset(tmp, users=3, samples_per_gesture=8, noise_per_user=8, seed=1)
        for s in iter_dataset(tmp):
            by.setdefault("classic-" + s.user, ("classic", []))[1].append(s)
    if pen:
        from robochat.gestures.training.corpus import PEN_TEST_SUBJECTS, load_pen

        try:
            for s in load_pen(PEN_TEST_SUBJECTS):
                by.setdefault(s.user, ("pen", []))[1].append(s)
        except SourceError as exc:
            print(f"no pen strokes: {exc}", file=sys.stderr)
    return by


def run(db: GestureDatabase, per_gesture: int, trials: int, pen: bool = True) -> dict[str, dict[str, float]]:
    base_rec = Recognizer(db)
    tot: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    seconds: list[float] = []
    for user, (pop, samples) in held_out_divers(pen).items():
        gest = defaultdict(list)
        for s in samples:
            if s.is_gesture:
                gest[s.gesture].append(s)
        noise = [s for s in samples if not s.is_gesture]
        base_noise = sum(bool(base_rec.recognize(s.observation)) for s in noise)
        base_hits = {id(s): base_rec.recognize(s.observation).gesture == s.gesture for v in gest.values() for s in v}
        for t in range(trials):
            rng = np.random.default_rng([t, len(user), sum(map(ord, user))])
            train, test = [], []
            for _g, v in sorted(gest.items()):
                pick = set(rng.choice(len(v), size=min(per_gesture, len(v) - 1), replace=False).tolist())
                train += [v[i] for i in sorted(pick)]
                test += [v[i] for i in range(len(v)) if i not in pick]
            t0 = time.perf_counter()
            mine = enrol(db, [(s.gesture, s.path.name, s.observation) for s in train], diver=user)
            seconds.append(time.perf_counter() - t0)
            rec = Recognizer(mine)
            row = tot[pop]
            for s in test:
                r = rec.recognize(s.observation)
                row["n"] += 1
                row["correct"] += r.gesture == s.gesture
                row["rejected"] += r.gesture is None
                row["base_correct"] += base_hits[id(s)]
            row["noise"] += len(noise)
            row["fa"] += sum(bool(rec.recognize(s.observation)) for s in noise)
            row["base_fa"] += base_noise
    out = {p: dict(v) for p, v in tot.items()}
    out["_seconds"] = {"median": float(np.median(seconds)), "max": float(np.max(seconds))}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", help="base database (default: the shipped one)")
    ap.add_argument("--per-gesture", type=int, default=2)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--no-pen", action="store_true", help="leave out the $1 subjects")
    add_write_option(ap)
    args = ap.parse_args(argv)
    db = GestureDatabase.load(args.db) if args.db else default_database()
    res = run(db, args.per_gesture, args.trials, pen=not args.no_pen)
    rows = []
    for pop in ("families", "classic", "pen"):
        if pop not in res:
            continue
        r = res[pop]
        rows.append(
            [
                pop,
                int(r["n"]),
                f"{100 * r['base_correct'] / r['n']:.1f} %",
                f"{100 * r['correct'] / r['n']:.1f} %",
                f"{100 * r['rejected'] / r['n']:.1f} %",
                f"{int(r['base_fa'])} of {int(r['noise'])}",
                f"{int(r['fa'])} of {int(r['noise'])}",
            ]
        )
    body = markdown_table(
        [
            "held-out divers",
            "tests",
            "base: accepted and correct",
            "enrolled: accepted and correct",
            "enrolled: rejected",
            "base: non-gestures accepted",
            "enrolled: non-gestures accepted",
        ],
        rows,
    )
    body += (
        f"\n\n{args.per_gesture} samples per gesture enrolled, {args.trials} trials per diver; "
        f"enrolment took {1000 * res['_seconds']['median']:.0f} ms (median; max "
        f"{1000 * res['_seconds']['max']:.0f} ms)."
    )
    where = machine()  # one reading of the load for the printed and the written copy
    print(f"Machine: {where}\n\n{body}")
    if args.write:
        write_section(
            "enrolment",
            "Enrolment: one diver, two samples per gesture",
            command=invocation(argv),
            machine=where,
            body=body,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
