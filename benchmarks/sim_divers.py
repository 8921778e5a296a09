"""The shipped default database on simulated divers it has not seen: the README's table.

    python benchmarks/sim_divers.py [--seeds 1-9] [--db DB.json] [--json out.json]

Each seed is ``generate_dataset(DIR, seed=S, noise_per_user=10)``: 6 divers, 360 gestures and
60 non-gestures (the default database was trained on seed 0). Per seed: accepted and correct,
rejected, top-2, gestures accepted as another, non-gestures accepted; then the seeds pooled by
threes, and the hindsight ceiling: the share of gestures accepted and correct when each
gesture's threshold is set just below every non-gesture of all the seeds that passes the ratio
test (the best any threshold rule could do with no non-gesture accepted). Data go to a
temporary folder.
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

from robochat.gestures import Recognizer, default_database, iter_dataset  # noqa: E402
from robochat.gestures.database import GestureDatabase  # noqa: E402
from robochat.gestures.simulate import generate_dataset  # noqa: E402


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
    args = ap.parse_args(argv)
    db = GestureDatabase.load(args.db) if args.db else default_database()
    # The ratio test only (no threshold): the database's own decision is this one plus its
    # thresholds, and the ceiling needs the errors of what passes the ratio test.
    loose = Recognizer(db, threshold=math.inf, max_ratio=db.max_ratio)
    rows = []
    everything: list[tuple[str, str | None, float, bool]] = []
    with tempfile.TemporaryDirectory(prefix="robochat-sim-") as tmp:
        for seed in _seeds(args.seeds):
            root = Path(tmp) / f"seed{seed}"
            generate_dataset(root, seed=seed, noise_per_user=10)
            n = right = rejected = wrong = top2 = fa = noise = 0
            for s in iter_dataset(root):
                r = loose.recognize(s.observation)
                everything.append((s.gesture, r.best, r.error, r.gesture is not None))
                accepted = r.gesture if r.gesture is not None and r.error <= db.threshold_for(r.gesture) else None
                if not s.is_gesture:
                    noise += 1
                    fa += accepted is not None
                    continue
                n += 1
                right += accepted == s.gesture
                rejected += accepted is None
                wrong += accepted is not None and accepted != s.gesture
                top2 += s.gesture in (r.best, r.runner_up)
            rows.append({"seed": seed, "n": n, "correct": right, "rejected": rejected, "wrong": wrong,
                         "top2": top2, "noise": noise, "false_accepts": fa})
    print(f"Machine: {machine()}\n")
    print("| divers | accepted and correct | rejected | top-2 | gestures accepted as another | non-gestures accepted |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| seed {r['seed']} | {100 * r['correct'] / r['n']:.1f} % | {100 * r['rejected'] / r['n']:.1f} % | "
              f"{100 * r['top2'] / r['n']:.1f} % | {r['wrong']} | {r['false_accepts']} of {r['noise']} |")
    for i in range(0, len(rows), 3):
        grp = rows[i : i + 3]
        n = sum(r["n"] for r in grp)
        print(f"seeds {', '.join(str(r['seed']) for r in grp)}: {100 * sum(r['correct'] for r in grp) / n:.1f} % "
              f"accepted and correct, {sum(r['false_accepts'] for r in grp)} non-gestures accepted")
    limit: dict[str | None, float] = {}
    for truth, best, err, passed in everything:
        if truth.startswith("_") and passed:
            limit[best] = min(limit.get(best, math.inf), err)
    good = sum(1 for t, b, e, p in everything if not t.startswith("_") and p and b == t and e < limit.get(b, math.inf))
    total = sum(1 for t, *_ in everything if not t.startswith("_"))
    print(f"hindsight ceiling with no non-gesture accepted: {100 * good / total:.1f} % of {total}")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
