"""Enrolment (issue 11 item 2, issue 24 items 3-4) on divers and people the base never saw.

    python benchmarks/enrolment.py [--db BASE.json] [--divers families,classic,pen,pen16,...]
                                   [--per-gesture 2] [--trials 3] [--no-midair] [--write]

For each held-out diver and trial: enrol ``--per-gesture`` random samples of each gesture
(``robochat.gestures.training.enrol.enrol``) into the base database (the shipped one by
default), then recognise the diver's other gesture samples and their non-gestures with the base
and with the enrolled database. Divers: the test families of ``robochat.gestures.sim.families``
(seed 1, never used in training), the old simulator's divers of seed 1, and the $1 subjects
s05-s06 (their triangles and rectangles enrolled; their 14 other classes are the non-gestures).
Every enrolled database also meets the real mid-air movements of 13 other people (3DTCGS, its
16 planar classes that are neither triangle nor rectangle, every other sample): non-gestures of
people nobody enrolled. ``pen16``: the $1 vocabulary itself (16 classes), a base trained on
s01-s04, enrolling s05-s06. Leave one simulator out (``classic->families``,
``families->classic``): a base trained and calibrated on one simulator only (as
benchmarks/generalisation.py does), enrolling new divers of the other: divers whose style the
base has never seen, the situation enrolment is for.

Beside it, the diver's own ceiling: the user-dependent protocol on the same divers (a database
trained on the diver's samples alone, best match correct, no acceptance), with the same samples
(E = ``--per-gesture``) and with 3 per gesture (E = 3). Last, the collisions check
(``robochat gestures check``): each pair's margin measured on the enrolled samples, against how
often the diver's other drawings of that pair then fail (refused or read as the other).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Sequence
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
from robochat.gestures.training import train_database  # noqa: E402
from robochat.gestures.training.collisions import check_collisions  # noqa: E402
from robochat.gestures.training.enrol import enrol  # noqa: E402

POPULATIONS = ("families", "classic", "pen", "pen16", "classic->families", "families->classic")
#: Populations of the diver vocabulary and the shipped base.
DIVER_VOCABULARY = ("families", "classic", "pen")
#: Leave one simulator out: a base trained and calibrated on one simulator, the other's divers.
CROSS = ("classic->families", "families->classic")
#: The margin buckets of the collisions table (upper bounds).
BUCKETS = (1.0, 1.25, 1.5, 2.0, 3.0, math.inf)


def held_out_divers(pen: bool = True, which: Sequence[str] = POPULATIONS) -> dict[str, tuple[str, list[Sample]]]:
    """``{user: (population, samples)}`` of divers and people no training ever used."""
    from robochat.gestures.observation import iter_dataset
    from robochat.gestures.sim.simulate import generate_dataset

    by: dict[str, tuple[str, list[Sample]]] = {}
    if "families" in which:
        for s in family_samples(TEST_FAMILIES, divers=2, per_gesture=8, noise=8, seed=1):
            by.setdefault(s.user, ("families", []))[1].append(s)
    if "classic" in which:
        with tempfile.TemporaryDirectory() as tmp:
            generate_dataset(tmp, users=3, samples_per_gesture=8, noise_per_user=8, seed=1)
            for s in iter_dataset(tmp):
                by.setdefault("classic-" + s.user, ("classic", []))[1].append(s)
    if pen and "pen" in which:
        from robochat.gestures.training.corpus import PEN_TEST_SUBJECTS, load_pen

        try:
            for s in load_pen(PEN_TEST_SUBJECTS):
                by.setdefault(s.user, ("pen", []))[1].append(s)
        except SourceError as exc:
            print(f"no pen strokes: {exc}", file=sys.stderr)
    for pop in (p for p in CROSS if p in which):
        for s in _cross_divers(pop):
            by.setdefault(f"{pop}-{s.user}", (pop, []))[1].append(s)
    if pen and "pen16" in which:
        for s in _pen_subjects(PEN16_TEST, ("slow", "medium", "fast")):
            by.setdefault("pen16-" + s.user, ("pen16", []))[1].append(s)
    return by


#: ``pen16``: the $1 vocabulary itself (16 classes, all gestures), a base trained on the
#: subjects the shipped database trains on, enrolling the two it never saw.
PEN16_TRAIN = ("s01", "s02", "s03", "s04")
PEN16_TEST = ("s05", "s06")


def _pen_subjects(subjects: Sequence[str], speeds: Sequence[str]) -> list[Sample]:
    """The $1 logs of ``subjects`` at ``speeds``, every class under its own name (user
    ``<subject>-<speed>``); empty when the logs are absent."""
    from dataclasses import replace as _replace

    from robochat.gestures.data.importers import import_dollar_xml
    from robochat.gestures.observation import iter_dataset
    from robochat.gestures.training.corpus import dollar_logs

    try:
        logs = dollar_logs()
    except SourceError as exc:
        print(f"no pen strokes: {exc}", file=sys.stderr)
        return []
    out: list[Sample] = []
    with tempfile.TemporaryDirectory() as tmp:
        for sub in subjects:
            src = next(p for p in sorted(logs.iterdir()) if p.name.split(" ")[0] == sub)
            for speed in speeds:
                import_dollar_xml(src / speed, Path(tmp) / sub / speed)
                got = iter_dataset(Path(tmp) / sub / speed)
                out += [_replace(s, user=f"{sub}-{speed}") for s in got]
    return out


def _cross_divers(pop: str) -> list[Sample]:
    """New divers (seed 1) of the simulator ``pop`` tests on."""
    import _crosssource as cs

    if pop.endswith("families"):
        return cs.families(1, divers=1, per_gesture=6, noise=6)
    return cs.classic(1, users=6, per_gesture=6, noise=6)


def cross_base(pop: str) -> GestureDatabase:
    """The base of ``pop`` (``<trained on>-><tested on>``): trained on the first simulator's
    divers and calibrated on their held-out folds, as benchmarks/generalisation.py does."""
    from dataclasses import replace as _replace

    import _crosssource as cs

    a = pop.split("->")[0]
    if a == "classic":
        train = cs.classic(0, users=6, per_gesture=5, noise=5)
    else:
        train = cs.families(0, divers=1, per_gesture=4, noise=4)
    cal = cs.calibrated(train, a)
    thr, model = cs.fit(cs.held_out(cal, lambda db: db), cal.db.gestures)
    return _replace(cal.db, thresholds=thr, threshold=max(thr.values()), acceptance=model)


def pen16_base() -> GestureDatabase | None:
    """A database of the 16 $1 classes from :data:`PEN16_TRAIN` (medium speed, every other
    sample, 2 references a class; thresholds from training, no acceptance model)."""
    got = _pen_subjects(PEN16_TRAIN, ("medium",))
    return train_database(got[::2], per_gesture=2) if got else None


#: 3DTCGS classes that are deliberately 3-D: their x-y projections may be any planar shape (a
#: projected 3-D polyline is often a half arrow), so they are no non-gestures (as in
#: gesture_accuracy.py's ``midair-2d``).
THREE_D = ("poly3d", "arc3d")


def midair_non_gestures(every: int = 2) -> list[Sample]:
    """3DTCGS planar movements that are neither triangle nor rectangle (every ``every``-th)."""
    from robochat.gestures.data.importers import import_midair_json
    from robochat.gestures.observation import iter_dataset
    from robochat.gestures.training.corpus import dollar_logs

    try:  # beside the $1 logs in the shared datasets
        archive = dollar_logs().parents[1] / "midair-3d-trajectories" / "3DTCGS.tar.xz"
    except SourceError as exc:
        print(f"no mid-air set: {exc}", file=sys.stderr)
        return []
    if not archive.is_file():
        print(f"no mid-air set: {archive} is not there", file=sys.stderr)
        return []
    with tempfile.TemporaryDirectory() as tmp:
        import_midair_json(archive, tmp)
        got = [
            s
            for s in iter_dataset(tmp)
            if s.gesture not in ("triangle", "rectangle") and not s.gesture.lower().startswith(THREE_D)
        ]
    return got[::every]


def _split(gest: dict[str, list[Sample]], per_gesture: int, rng: np.random.Generator) -> tuple[list, list]:  # type: ignore[type-arg]
    train, test = [], []
    for _g, v in sorted(gest.items()):
        pick = set(rng.choice(len(v), size=min(per_gesture, len(v) - 1), replace=False).tolist())
        train += [v[i] for i in sorted(pick)]
        test += [v[i] for i in range(len(v)) if i not in pick]
    return train, test


def _ceiling(train: Sequence[Sample], test: Sequence[Sample], per_gesture: int) -> tuple[int, int]:
    """The user-dependent protocol on one split: (best match correct, tests)."""
    own = Recognizer(train_database(list(train), per_gesture=per_gesture), threshold=math.inf, max_ratio=math.inf)
    return sum(own.recognize(s.observation).best == s.gesture for s in test), len(test)


def _margins(mine: GestureDatabase, train: Sequence[Sample], outcome: dict[int, tuple[Sample, str | None]],
             buckets: dict[float, list[int]]) -> None:  # fmt: skip
    """Each pair's margin on the enrolled samples, and how many of the diver's other drawings of
    the pair failed with the other gesture of the pair their nearest rival."""
    report = check_collisions(mine, [(s.gesture, f"{s.gesture}/{s.path.name}", s.observation) for s in train])
    for p in report.pairs:
        top = next(b for b in BUCKETS if p.margin <= b)
        mine_tests = [(s, r) for s, r in outcome.values() if s.gesture in (p.first, p.second)]
        other = {p.first: p.second, p.second: p.first}
        failed = sum(r != s.gesture and r == other[s.gesture] for s, r in mine_tests)
        buckets[top][0] += 1
        buckets[top][1] += failed
        buckets[top][2] += len(mine_tests)


def run(db: GestureDatabase, per_gesture: int, trials: int, pen: bool = True, which: Sequence[str] = POPULATIONS,
        midair: bool = True) -> dict[str, dict[str, float]]:  # fmt: skip
    bases = {p: db for p in DIVER_VOCABULARY}
    if "pen16" in which and pen:
        pen16 = pen16_base()
        if pen16 is not None:
            bases["pen16"] = pen16
    for pop in (p for p in CROSS if p in which):
        bases[pop] = cross_base(pop)
    recs = {id(b): Recognizer(b) for b in bases.values()}
    tot: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    buckets = {g: {b: [0, 0, 0] for b in BUCKETS} for g in ("six gestures", "$1 16 classes")}
    drawings = {g: {b: [0, 0, 0] for b in BUCKETS} for g in buckets}
    seconds: list[float] = []
    far = midair_non_gestures() if midair else []
    far_of: dict[str, int] = {}  # per population, the mid-air movements its base accepts
    for user, (pop, samples) in held_out_divers(pen, which).items():
        base = bases[pop]
        base_rec = recs[id(base)]
        far_here = far if pop != "pen16" else []
        if pop not in far_of:
            far_of[pop] = sum(bool(base_rec.recognize(s.observation)) for s in far_here)
        base_far = far_of[pop]
        group = "$1 16 classes" if pop == "pen16" else "six gestures"
        gest = defaultdict(list)
        for s in samples:
            if s.is_gesture:
                gest[s.gesture].append(s)
        noise = [s for s in samples if not s.is_gesture]
        base_noise = sum(bool(base_rec.recognize(s.observation)) for s in noise)
        base_hits = {id(s): base_rec.recognize(s.observation).gesture == s.gesture for v in gest.values() for s in v}
        for t in range(trials):
            rng = np.random.default_rng([t, len(user), sum(map(ord, user))])
            train, test = _split(gest, per_gesture, rng)
            t0 = time.perf_counter()
            mine = enrol(base, [(s.gesture, f"{s.gesture}/{s.path.name}", s.observation) for s in train], diver=user)
            seconds.append(time.perf_counter() - t0)
            rec = Recognizer(mine)
            row = tot[pop]
            outcome = {}
            for s in test:
                r = rec.recognize(s.observation)
                outcome[id(s)] = (s, r.gesture if r else r.best)
                others = [v for h, v in r.scores.items() if h != s.gesture]
                own = r.scores.get(s.gesture, math.inf)
                if others and own < math.inf:
                    margin = min(others) / own if own > 0 else math.inf
                    cell = drawings[group][next(b for b in BUCKETS if margin <= b)]
                    cell[1] += r.gesture != s.gesture
                    cell[2] += 1
                row["n"] += 1
                row["correct"] += r.gesture == s.gesture
                row["rejected"] += r.gesture is None
                row["wrong"] += r.gesture is not None and r.gesture != s.gesture
                row["base_correct"] += base_hits[id(s)]
            _margins(mine, train, outcome, buckets[group])
            row["noise"] += len(noise)
            row["fa"] += sum(bool(rec.recognize(s.observation)) for s in noise)
            row["base_fa"] += base_noise
            row["far"] += len(far_here)
            row["far_fa"] += sum(bool(rec.recognize(s.observation)) for s in far_here)
            row["base_far_fa"] += base_far if far_here else 0
            for key, e in (("ud", per_gesture), ("ud3", 3)):
                tr, te = (train, test) if e == per_gesture else _split(gest, e, rng)
                k, n = _ceiling(tr, te, e)
                row[key] += k
                row[key + "_n"] += n
    out = {p: dict(v) for p, v in tot.items()}
    out["_seconds"] = {"median": float(np.median(seconds)), "max": float(np.max(seconds))}
    out["_margins"] = {g: {str(b): v for b, v in per.items()} for g, per in buckets.items()}  # type: ignore[misc]
    out["_drawings"] = {g: {str(b): v for b, v in per.items()} for g, per in drawings.items()}  # type: ignore[misc]
    return out


def _pct(k: float, n: float) -> str:
    return f"{100 * k / n:.1f} %" if n else "-"


def tables(res: dict[str, dict[str, float]], per_gesture: int) -> str:
    rows = []
    for pop in POPULATIONS:
        if pop not in res:
            continue
        r = res[pop]
        far = f"{int(r['base_far_fa'])} / {int(r['far_fa'])} of {int(r['far'])}" if r["far"] else "-"
        noise = f"{int(r['base_fa'])} / {int(r['fa'])} of {int(r['noise'])}" if r["noise"] else "-"
        rows.append([pop, int(r["n"]), _pct(r["base_correct"], r["n"]),
                     f"**{_pct(r['correct'], r['n'])}**",
                     _pct(r["rejected"], r["n"]), int(r["wrong"]),
                     noise, far,
                     _pct(r["ud"], r["ud_n"]), _pct(r["ud3"], r["ud3_n"])])  # fmt: skip
    body = markdown_table(
        ["held-out divers", "tests", "base: accepted and correct", "enrolled: accepted and correct",
         "enrolled: rejected", "enrolled: accepted as another", "their non-gestures accepted: base / enrolled",
         "mid-air non-gestures accepted: base / enrolled", f"ceiling: user-dependent top-1, E={per_gesture}",
         "ceiling: E=3"],
        rows,
    )  # fmt: skip
    groups = [g for g, per in res["_margins"].items() if any(v[0] for v in per.values())]  # type: ignore[union-attr]
    mrows = []
    lo = 0.0
    for b in BUCKETS:
        label = f"{lo:g}-{b:g}x" if math.isfinite(b) else f"> {lo:g}x"
        row: list[object] = [label]
        for g in groups:
            pairs, failed, n = res["_margins"][g][str(b)]  # type: ignore[index]
            _, d_failed, d_n = res["_drawings"][g][str(b)]  # type: ignore[index]
            row += [pairs, f"{_pct(failed, n)} ({failed} of {n})", f"{_pct(d_failed, d_n)} ({d_failed} of {d_n})"]
        mrows.append(row)
        lo = b
    head = ["margin"]
    for g in groups:
        head += [f"{g}: pairs of the enrolled samples", "their other drawings read as the other",
                 "drawings at this margin not accepted as theirs"]  # fmt: skip
    body += "\n\n" + markdown_table(head, mrows)
    return body


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", help="base database (default: the shipped one)")
    ap.add_argument("--divers", default=",".join(POPULATIONS), help="comma list of families, classic, pen")
    ap.add_argument("--per-gesture", type=int, default=2)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--no-pen", action="store_true", help="leave out the $1 subjects")
    ap.add_argument("--no-midair", action="store_true", help="leave out the mid-air non-gestures")
    add_write_option(ap)
    args = ap.parse_args(argv)
    db = GestureDatabase.load(args.db) if args.db else default_database()
    which = tuple(w for w in args.divers.split(",") if w)
    res = run(db, args.per_gesture, args.trials, pen=not args.no_pen, which=which, midair=not args.no_midair)
    body = tables(res, args.per_gesture)
    body += (
        f"\n\n{args.per_gesture} samples per gesture enrolled, {args.trials} trials per diver; base "
        f"{args.db or 'the shipped database'} for families, classic and pen, its own for pen16 and the "
        "leave-one-simulator-out rows (`<trained on>-><enrolled divers>`); enrolment took "
        f"{1000 * res['_seconds']['median']:.0f} ms "
        f"(median; max {1000 * res['_seconds']['max']:.0f} ms). Non-gesture columns: accepted by the base, "
        "then by the enrolled databases (summed over trials). Second table "
        "(docs/gestures.md, \"Collisions\"): every pair of gestures of every enrolled database by its margin "
        "on the enrolled samples, and how often the diver's other drawings of the pair were then read as the "
        "other (accepted or ranked first); last column: the diver's other drawings by their own margin in "
        "the enrolled database (the best other gesture's error over their own gesture's), and how many of "
        "them were not accepted as their gesture."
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
