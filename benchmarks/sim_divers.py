"""The shipped default database on simulated divers it has not seen: the README's table.

    python benchmarks/sim_divers.py [--seeds 1-9] [--db DB.json] [--json out.json] [--write]

Each seed is ``generate_dataset(DIR, seed=S, noise_per_user=10)``: 6 divers, 360 gestures and
60 non-gestures (the default database was trained on seed 0). Per seed: accepted and correct,
rejected, top-2, gestures accepted as another, non-gestures accepted; then the seeds pooled by
threes, and the hindsight ceiling: the share of gestures accepted and correct when each
gesture's threshold is set just below every non-gesture of all the seeds that passes the ratio
test (the best any threshold rule could do with no non-gesture accepted), and per gesture how close
the closest non-gestures come. Data go to a temporary folder. ``--write`` puts the tables into
docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, sig, write_section  # noqa: E402

from robochat.gestures import Recognizer, default_database, iter_dataset  # noqa: E402
from robochat.gestures.database import GestureDatabase  # noqa: E402
from robochat.gestures.sim.simulate import generate_dataset  # noqa: E402


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-9", help="e.g. 1-9 or 1,4,7")
    ap.add_argument("--db", help="database (default: the shipped one)")
    ap.add_argument("--json", help="write the rows here")
    add_write_option(ap)
    args = ap.parse_args(argv)
    db = GestureDatabase.load(args.db) if args.db else default_database()
    # The decision as shipped (thresholds, or the acceptance model where the database has one)
    # and, from the same matching, the best candidate: the ceiling needs the errors of what
    # passes the ratio test.
    shipped = Recognizer(db)
    rows = []
    everything: list[tuple[str, str | None, float, bool]] = []
    with tempfile.TemporaryDirectory(prefix="robochat-sim-") as tmp:
        for seed in _seeds(args.seeds):
            root = Path(tmp) / f"seed{seed}"
            generate_dataset(root, seed=seed, noise_per_user=10)
            n = right = rejected = wrong = top2 = fa = noise = 0
            for s in iter_dataset(root):
                got, weighed = shipped.weigh(s.observation, 1)
                c = weighed[0] if weighed else None
                best, runner = (c.gesture, c.runner_up) if c else (None, None)
                everything.append((s.gesture, best, c.error if c else math.inf, bool(c and c.passes_ratio)))
                accepted = got.gesture
                if not s.is_gesture:
                    noise += 1
                    fa += accepted is not None
                    continue
                n += 1
                right += accepted == s.gesture
                rejected += accepted is None
                wrong += accepted is not None and accepted != s.gesture
                top2 += s.gesture in (best, runner)
            rows.append(
                {
                    "seed": seed,
                    "n": n,
                    "correct": right,
                    "rejected": rejected,
                    "wrong": wrong,
                    "top2": top2,
                    "noise": noise,
                    "false_accepts": fa,
                }
            )
    table = markdown_table(
        ["divers", "accepted and correct", "rejected", "top-2", "gestures accepted as another",
         "non-gestures accepted"],
        [[f"seed {r['seed']}", _pct(r["correct"], r["n"]), _pct(r["rejected"], r["n"]), _pct(r["top2"], r["n"]),
          r["wrong"], f"{r['false_accepts']} of {r['noise']}"] for r in rows],
    )  # fmt: skip
    pooled = []
    for i in range(0, len(rows), 3):
        grp = rows[i : i + 3]
        n = sum(r["n"] for r in grp)
        pooled.append([", ".join(str(r["seed"]) for r in grp), _pct(sum(r["correct"] for r in grp), n),
                       _pct(sum(r["rejected"] for r in grp), n), sum(r["false_accepts"] for r in grp)])  # fmt: skip
    pooled_table = markdown_table(["seeds", "accepted and correct", "rejected", "non-gestures accepted"], pooled)
    limit: dict[str | None, float] = {}
    for truth, best, err, passed in everything:
        if truth.startswith("_") and passed:
            limit[best] = min(limit.get(best, math.inf), err)
    good = sum(1 for t, b, e, p in everything if not t.startswith("_") and p and b == t and e < limit.get(b, math.inf))
    total = sum(1 for t, *_ in everything if not t.startswith("_"))
    ceiling = f"Hindsight ceiling with no non-gesture accepted: {100 * good / total:.1f} % of {total} gestures."
    close = markdown_table(
        ["gesture", "trained threshold", "its own (median error, n)", "non-gestures closest to it (lowest error, n)",
         "non-gestures below its median", "non-gestures at or below its threshold",
         "its own at or below its threshold"],
        closeness(everything, db),
    )  # fmt: skip
    print(f"Machine: {machine()}\n")
    print(table)
    print()
    print(pooled_table)
    print(ceiling)
    print()
    print(close)
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "rows": rows}, indent=1) + "\n")
    if args.write:
        body = "\n".join([
            f"{'The shipped default database' if not args.db else f'The database `{args.db}`'} on simulated "
            "divers of the seeds below: each seed is "
            "`generate_dataset(DIR, seed=S, noise_per_user=10)`, 6 divers, 360 gestures and 60 non-gestures. "
            "One seed by hand: `robochat gestures eval DIR --json`.\n",
            table, "\nPooled by threes:\n", pooled_table, "\n" + ceiling + " (Each gesture's threshold set in "
            "hindsight just below every non-gesture of these seeds that passes the ratio test.)\n",
            "How close the non-gestures come, per gesture (errors of what passes the ratio test, all seeds):\n",
            close,
        ])  # fmt: skip
        path = write_section("sim_divers", "Simulated divers unseen by the shipped database", command=invocation(argv),
                             machine=machine(), body=body)  # fmt: skip
        print(f"wrote {path}")
    return 0


def _pct(k: int, n: int) -> str:
    return f"{100 * k / n:.1f} %" if n else "-"


def closeness(everything: list[tuple[str, str | None, float, bool]], db: GestureDatabase) -> list[list[object]]:
    """Per gesture: its threshold, its own samples' errors, and the non-gestures it is closest to."""
    out: list[list[object]] = []
    for g in db.gestures:
        own = sorted(e for t, b, e, p in everything if t == g and b == g and p)
        noise = sorted(e for t, b, e, p in everything if t.startswith("_") and b == g and p)
        thr = db.threshold_for(g)
        median = own[len(own) // 2] if own else math.inf
        out.append([
            g, sig(thr, 2), f"{sig(median, 2)} ({len(own)})" if own else "-",
            f"{sig(noise[0], 2)} ({len(noise)})" if noise else "none", sum(e < median for e in noise),
            sum(e <= thr for e in noise), sum(e <= thr for e in own),
        ])  # fmt: skip
    return out


if __name__ == "__main__":
    sys.exit(main())
