"""Speed of RoboChat's gesture recogniser, beside the clean-room $1 in the same run.

Measures the median time per observation (one core: BLAS threads are pinned to 1) of:

1. the six-gesture default database with **all 8 variants** on every reference (the target:
   <= 1 ms), the default database as trained (its learnt variants), and the paper's method
   (``ICPConfig(method="paper")``: observed points, 30 alternated iterations, no pruning);
2. a 16-gesture E=3 database from the shared $1 logs (one subject, trimming windows off as
   training decides for pen data) against the clean-room $1 with the same 48 templates (the
   target: no slower than $1);
3. how the time grows with points per observation (resampling N) and with references.

With numba installed (``pip install '.[fast]'``) the refinement loop is compiled
(robochat/gestures/matching/_kernels.py, compiled before timing); rows marked "numpy loop" switch that off
in the same run.

Every number is a median over the observations of the best of ``--repeats`` rounds; ratios
are against $1 measured on the same observations in the same run.

Usage: ``python benchmarks/gesture_speed.py [--repeats 3] [--quick] [--json out.json] [--write]``
(``--write``: the tables into docs/performance.md).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, sig, write_section  # noqa: E402
from dollar1 import DollarOne, stroke_of  # noqa: E402

from robochat.gestures import (  # noqa: E402
    GESTURES,
    VARIANTS,
    GestureDatabase,
    ICPConfig,
    Observation,
    Recognizer,
    default_database,
)
from robochat.gestures.matching import icp, jit  # noqa: E402
from robochat.gestures.sim import simulate  # noqa: E402
from robochat.gestures.training import train_database  # noqa: E402


def median_ms(fn: Callable[[Observation], object], observations: Sequence[Observation], repeats: int) -> float:
    """Median over observations of the best of ``repeats`` timings, in ms."""
    best = np.full(len(observations), np.inf)
    for _ in range(repeats):
        for i, o in enumerate(observations):
            t = time.perf_counter()
            fn(o)
            best[i] = min(best[i], time.perf_counter() - t)
    return float(np.median(best) * 1000.0)


def all_variants(db: GestureDatabase) -> GestureDatabase:
    return replace(db, references=tuple(replace(r, variants=VARIANTS) for r in db.references))


def divers(n_per_gesture: int, seed: int) -> list[Observation]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_per_gesture):
        diver = simulate.SimulatedDiver.random(rng)
        for g in GESTURES:
            out.append(simulate.draw(g, rng, diver))
    return out


def dollar_for(db_samples: dict[str, list[Observation]]) -> DollarOne:
    d = DollarOne()
    for g, obs in db_samples.items():
        for o in obs:
            d.add_template(g, stroke_of(o))
    return d


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="fewer observations and table rows")
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    add_write_option(ap)
    args = ap.parse_args(argv)
    jit.warm_up()  # time the compiled kernel, not the numpy code that serves while it compiles
    reps = args.repeats
    n_obs = 4 if args.quick else 10
    out: dict[str, object] = {"machine": machine()}
    print(f"machine: {out['machine']}")

    test = divers(n_obs, seed=99)
    train_rng = np.random.default_rng(5)
    train = {g: [simulate.draw(g, train_rng) for _ in range(6)] for g in GESTURES}
    one_each = {g: v[:1] for g, v in train.items()}
    dollar6 = dollar_for(one_each)
    t_dollar6 = median_ms(lambda o: dollar6.recognize(stroke_of(o)), test, reps)

    base = default_database()
    rows: list[tuple[str, float, int]] = []
    # As shipped: thresholds and the acceptance model decide (the walk past a refused gesture).
    full = Recognizer(all_variants(base))
    rows.append(("default db, all 8 variants (fast)", median_ms(full.recognize, test, reps), len(full._refs)))
    if jit.kernel(wait=True) is not None:
        icp.USE_COMPILED = False
        rows.append(("  same, numpy loop (numba not used)", median_ms(full.recognize, test, reps), len(full._refs)))
        icp.USE_COMPILED = True
    else:
        print("numba is not installed: every row is the numpy loop (pip install '.[fast]')")
    learnt = Recognizer(base)
    rows.append(("default db, learnt variants (fast)", median_ms(learnt.recognize, test, reps), len(learnt._refs)))
    # ICP re-weighed by the vertex chains of its three best gestures (ICPConfig.vertex_weight).
    vert = Recognizer(replace(base, config=replace(base.config, vertex_weight=2.0, vertex_top=3)))
    rows.append(("  same, vertex re-weighing (top 3)", median_ms(vert.recognize, test, reps), len(vert._refs)))
    no_win = Recognizer(all_variants(replace(base, config=replace(base.config, windows=False))))
    rows.append(("  same, no trimming windows", median_ms(no_win.recognize, test, reps), len(no_win._refs)))
    paper_db = all_variants(train_database(train, per_gesture=2, config=ICPConfig(method="paper"), threshold=1.0))
    paper = Recognizer(paper_db, threshold=np.inf)
    paper_ms = median_ms(paper.recognize, test[: max(6, n_obs)], 1)
    rows.append(("paper method, 12 refs x 8 variants", paper_ms, len(paper._refs)))
    print("\n1. six gestures, simulated divers (ms per observation, median)")
    print(f"{'recogniser':42s} {'candidates':>10s} {'ms':>8s} {'x $1':>7s}")
    for name, ms, cands in rows:
        print(f"{name:42s} {cands:10d} {ms:8.3f} {ms / t_dollar6:7.2f}")
    print(f"{'clean-room $1, 6 templates':42s} {6:10d} {t_dollar6:8.3f} {1.0:7.2f}")
    out["six"] = {name: {"ms": ms, "candidates": c, "x_dollar": ms / t_dollar6} for name, ms, c in rows}
    out["six"]["dollar1"] = {"ms": t_dollar6, "candidates": 6, "x_dollar": 1.0}  # type: ignore[index]
    table_rows = [[name.strip(), c, sig(ms), sig(ms / t_dollar6)] for name, ms, c in rows]
    table_rows.append(["clean-room $1, 6 templates (peer)", 6, sig(t_dollar6), "1"])

    # 2. 16 gestures, E = 3, on the $1 logs (when the shared datasets are present).
    shared = Path(os.environ.get("ROBOCHAT_DATASETS", str(ROOT.parent / "shared" / "datasets")))
    logs = shared / "dollar1-unistroke" / "xml_logs"
    if logs.is_dir():
        from robochat.gestures.data.importers import import_dollar_xml
        from robochat.gestures.observation import iter_dataset

        with tempfile.TemporaryDirectory() as tmp:
            import_dollar_xml(logs / "s02", tmp)
            samples = [s for s in iter_dataset(tmp) if s.user.endswith("medium")] or list(iter_dataset(tmp))
        by: dict[str, list[Observation]] = {}
        for s in samples:
            by.setdefault(s.gesture, []).append(s.observation)
        tr16 = {g: v[:3] for g, v in by.items()}
        te16 = [o for v in by.values() for o in v[3 : 3 + (2 if args.quick else 7)]]
        db16 = train_database(tr16, per_gesture=3)
        r16 = Recognizer(db16, threshold=np.inf)
        d16 = dollar_for(tr16)
        t16 = median_ms(r16.recognize, te16, reps)
        t16d = median_ms(lambda o: d16.recognize(stroke_of(o)), te16, reps)
        r16all = Recognizer(all_variants(db16), threshold=np.inf)
        t16all = median_ms(r16all.recognize, te16, reps)
        icp.USE_COMPILED = False
        t16np = median_ms(r16.recognize, te16, reps)
        icp.USE_COMPILED = True
        print("\n2. sixteen gestures, E = 3, $1 logs (s02 medium)")
        print(f"{'recogniser':42s} {'candidates':>10s} {'ms':>8s} {'x $1':>7s}")
        print(f"{'ours (fast), learnt variants':42s} {len(r16._refs):10d} {t16:8.3f} {t16 / t16d:7.2f}")
        print(f"{'ours (fast), all 8 variants':42s} {len(r16all._refs):10d} {t16all:8.3f} {t16all / t16d:7.2f}")
        print(f"{'ours (fast), learnt variants, numpy loop':42s} {len(r16._refs):10d} {t16np:8.3f} {t16np / t16d:7.2f}")
        print(f"{'clean-room $1, 48 templates':42s} {48:10d} {t16d:8.3f} {1.0:7.2f}")
        table_rows += [
            ["16 gestures, E=3 database ($1 logs, s02 medium), learnt variants", len(r16._refs), sig(t16),
             sig(t16 / t16d)],
            ["  same, all 8 variants", len(r16all._refs), sig(t16all), sig(t16all / t16d)],
            ["  same, learnt variants, numpy loop", len(r16._refs), sig(t16np), sig(t16np / t16d)],
            ["clean-room $1, 48 templates (peer)", 48, sig(t16d), "1"],
        ]  # fmt: skip
        out["sixteen"] = {
            "ours_ms": t16,
            "ours_all_variants_ms": t16all,
            "ours_numpy_ms": t16np,
            "dollar1_ms": t16d,
            "candidates": len(r16._refs),
            "ratio": t16 / t16d,
        }
    else:
        print("\n2. skipped: the shared $1 logs are not present")

    # 3. Growth with points per observation and with references (all 8 variants, no windows).
    print("\n3. growth (fast method, all 8 variants, one window): ms per observation")
    sizes = (16, 32, 64) if args.quick else (16, 32, 64, 128)
    ks = (1, 2, 4) if args.quick else (1, 2, 4, 8)
    print("points \\ references".ljust(26) + "".join(f"{6 * k:>9d}" for k in ks))
    table: dict[str, dict[str, float]] = {}
    few = test[: max(6, n_obs)]
    for n in sizes:
        cfg = ICPConfig(points=n, windows=False)
        row = {}
        for k in ks:
            db = all_variants(
                train_database(
                    {g: v[:k] for g, v in train.items()},
                    per_gesture=k,
                    config=cfg,
                    threshold=1.0,
                    learn_variants=False,
                    cross_check=False,
                )
            )
            row[str(6 * k)] = median_ms(Recognizer(db, threshold=np.inf).recognize, few, reps)
        table[str(n)] = row
        print(f"{n:<26d}" + "".join(f"{row[str(6 * k)]:9.3f}" for k in ks))
    paper_row = {}
    for k in ks[:3]:
        db = all_variants(
            train_database(
                {g: v[:k] for g, v in train.items()},
                per_gesture=k,
                config=ICPConfig(method="paper"),
                threshold=1.0,
                learn_variants=False,
                cross_check=False,
            )
        )
        paper_row[str(6 * k)] = median_ms(Recognizer(db, threshold=np.inf).recognize, few[:6], 1)
    print(f"{'paper (observed points)':26s}" + "".join(f"{paper_row[str(6 * k)]:9.3f}" for k in ks[:3]))
    out["growth"] = table
    out["growth_paper"] = paper_row
    print(f"\n$1 (6 templates) on the same machine: {t_dollar6:.3f} ms")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    if args.write:
        compiled = "numba installed" if jit.kernel(wait=True) is not None else "numba not installed: numpy loop only"
        body = "\n".join([
            f"Median per observation of the best of {reps} rounds, one core (BLAS threads pinned to 1), {compiled}; "
            f"{len(test)} simulated-diver observations (seed 99). Each ratio is against the clean-room $1 "
            "(`benchmarks/dollar1.py`) timed on the same observations in the same run: the six-gesture rows against "
            "$1 with 6 templates, the 16-gesture rows against $1 with their 48. Targets: ≤ 1 ms for the six "
            "gestures with all 8 variants; no slower than $1 on the 16 gestures.\n",
            markdown_table(["recogniser", "candidates", "ms / observation", "x $1"],
                           [[r[0].replace("  same", "same"), *r[1:]] for r in table_rows]),
            "\nGrowth (fast method, all 8 variants, one window, trained from the simulator), ms per observation; "
            "the last row is the paper's method on the observed points.\n",
            markdown_table(["points \\ references", *(str(6 * k) for k in ks)],
                           [[n, *(sig(table[str(n)][str(6 * k)]) for k in ks)] for n in sizes]
                           + [["paper (observed points)", *(sig(paper_row[str(6 * k)]) for k in ks[:3]),
                               *([""] * (len(ks) - 3))]]),
        ])  # fmt: skip
        path = write_section(
            "gesture_speed", "Gesture recognition speed", command=invocation(argv), machine=out["machine"], body=body
        )  # type: ignore[arg-type]
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
