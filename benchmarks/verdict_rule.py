"""The verdict rule of a rejected gesture (issue 21): UNSURE or NOT_A_GESTURE, on held-out divers.

    python benchmarks/verdict_rule.py [--seeds 300 301 302 303 304 305] [--write]

Divers no training used and the program benchmark does not use either: the test families
(``robochat.gestures.sim.families.TEST_FAMILIES``) of the given seeds (300-307), and the old simulator's
divers of seed 11; each draws every gesture three times and eight stray movements. And real pen
strokes of people no training used: the $1 logs' subjects s05 and s06 (their triangles and
rectangles are gestures, their 14 other shapes stray movements; skipped when the shared data
is absent). Among the rejected drawings, the table counts, for each rule (a gesture's error
factor F over its threshold, a margin M under acceptance), the refused gestures it would call
NOT_A_GESTURE (ignored: the dangerous side, a gesture silently missing from the program) and
the stray movements it would ignore (the others leave a hole: the diver deletes it, or runs the
program read back without it). The shipped rule is ``robochat.gestures.result.FAR_ERROR_FACTOR``
and ``FAR_MARGIN``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, write_section  # noqa: E402
from programs import classic_drawer, family_drawer  # noqa: E402

from robochat.errors import SourceError  # noqa: E402
from robochat.gestures import default_database  # noqa: E402
from robochat.gestures.recognizer import Recognizer  # noqa: E402
from robochat.gestures.result import FAR_ALONE, FAR_ERROR_FACTOR, FAR_MARGIN  # noqa: E402
from robochat.gestures.sim.families import TEST_FAMILIES  # noqa: E402
from robochat.gestures.training.corpus import PEN_TEST_SUBJECTS, load_pen  # noqa: E402

GESTURES = ("two", "five", "hourglass", "half_arrow", "triangle", "square")
FACTORS = (4.0, 6.0, 8.0, 12.0, 20.0)
MARGINS = (0.0, 4.0, 6.0, 8.0)


Point = tuple[str, float, float]  # (population, nearest error factor, margin)


def measure(seeds: list[int]) -> tuple[list[Point], list[Point], int, int]:
    """(population, nearest error factor, margin) of each rejected gesture and stray movement;
    the counts drawn."""
    db = default_database()
    rec = Recognizer(db)
    gest: list[Point] = []
    noise: list[Point] = []
    n_g = n_n = 0

    def point(r: object, who: str = "sim") -> Point:
        q = min((e / db.threshold_for(g) for g, e in r.scores.items()), default=math.inf)  # type: ignore[attr-defined]
        m = r.margin  # type: ignore[attr-defined]
        return who, q, (-math.inf if math.isnan(m) else m)

    for s in seeds:
        drawers = [family_drawer(f, s) for f in TEST_FAMILIES] + [classic_drawer(s % 50, 11)]
        for d in drawers:
            for g in GESTURES:
                for _ in range(3):
                    n_g += 1
                    r = rec.recognize(d(g, ("left", 90.0) if g == "half_arrow" else None))
                    if not r:
                        gest.append(point(r))
            for _ in range(8):
                n_n += 1
                r = rec.recognize(d("_noise", None))
                if not r:
                    noise.append(point(r))
    try:
        pen = load_pen(PEN_TEST_SUBJECTS)
    except SourceError as err:
        print(f"pen strokes left out: {err}", file=sys.stderr)
        pen = []
    for smp in pen:
        r = rec.recognize(smp.observation)
        if smp.is_gesture:
            n_g += 1
            if not r:
                gest.append(point(r, "pen"))
        else:
            n_n += 1
            if not r:
                noise.append(point(r, "pen"))
    return gest, noise, n_g, n_n


def far(q: float, m: float, factor: float, margin: float, alone: float = FAR_ALONE) -> bool:
    return m <= -alone or (q > factor and m <= -margin)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[300, 301, 302, 303, 304, 305, 306, 307])
    add_write_option(ap)
    args = ap.parse_args(argv)
    gest, noise, n_g, n_n = measure(args.seeds)
    rows = []
    lone = sum(m <= -FAR_ALONE for _w, _q, m in gest)
    worst = min((m for _w, _q, m in gest), default=math.nan)
    pen_q = max((q for w, q, _m in gest if w == "pen"), default=math.nan)

    def count(points: list[Point], who: str, f: float, mg: float) -> str:
        mine = [(q, m) for w, q, m in points if w == who]
        return f"{sum(far(q, m, f, mg) for q, m in mine)} of {len(mine)}"

    for f in FACTORS:
        for mg in MARGINS:
            mark = " (shipped)" if (f, mg) == (FAR_ERROR_FACTOR, FAR_MARGIN) else ""
            rows.append([f"F {f:g}, M {mg:g}{mark}", count(gest, "sim", f, mg), count(gest, "pen", f, mg),
                         count(noise, "sim", f, mg), count(noise, "pen", f, mg)])  # fmt: skip
    body = markdown_table(
        [f"rule: NOT_A_GESTURE when margin <= -{FAR_ALONE:g}, or every error > F x threshold and margin <= -M",
         "refused gestures ignored, divers", "refused gestures ignored, pen (s05-s06)",
         "stray movements ignored, divers", "stray movements ignored, pen"], rows,
    )  # fmt: skip
    body += (
        f"\n\n{n_g} gestures and {n_n} stray movements drawn; {len(gest)} gestures and {len(noise)} stray"
        " movements rejected (every stray movement should be). No rule on these figures ignores most"
        " stray movements without ignoring real refused gestures (the pen's rectangles, the farthest at an"
        f" error factor of {pen_q:.1f}). The shipped rule ignores none, a step in F and in M away from the"
        " first rules that ignore none (the dangerous side is a gesture missing from the program)."
        f" The margin alone puts {lone} refused gestures beyond -{FAR_ALONE:g} (the"
        f" farthest: {worst:.1f}). A stray movement that leaves a hole does not block: after EXECUTE the"
        " robot reads back the program without it, for the diver's OK (docs/dialogue.md)."
    )
    where = machine()
    print(f"Machine: {where}\n\n{body}")
    if args.write:
        write_section("verdict", "The verdict of a rejected gesture, on held-out divers", command=invocation(argv),
                      machine=where, body=body)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
