"""Whole programs dictated with cards and gestures by divers the database never saw (issue 11 item 4).

    python benchmarks/programs.py [--db DB.json] [--divers 4] [--write]

For each held-out diver and each script below, a session journal is written: the cards as
counted, the gestures as observations drawn by that diver (families of
``robochat.gestures.sim.families.TEST_FAMILIES``, which no training used, seed 2; and the old
simulator's divers of seed 3). Each journal is replayed (``robochat.live.replay``, as
``robochat replay J --trace T``) with and without grammar-aware choice. A program counts when
its trace holds exactly the intended actions and parameters: those of the same program shown
on cards alone. A last column lets each diver redraw, once, a gesture the feedback refused.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, write_section  # noqa: E402

from robochat.gestures import default_database  # noqa: E402
from robochat.gestures.database import GestureDatabase  # noqa: E402
from robochat.gestures.observation import Observation  # noqa: E402
from robochat.gestures.recognizer import Recognizer  # noqa: E402
from robochat.gestures.sim.families import (  # noqa: E402
    FAMILY_NOISE,
    TEST_FAMILIES,
    draw_family_gesture,
    draw_family_noise,
    family_biases,
    family_traits,
)
from robochat.gestures.sim.simulate import SimulatedDiver, simulate, simulate_noise  # noqa: E402
from robochat.interpreter.trace import read_trace  # noqa: E402
from robochat.live.feedback import CardEvent, GestureEvent  # noqa: E402
from robochat.live.journal import Journal  # noqa: E402
from robochat.live.replay import replay  # noqa: E402

# (name, steps, intended program). A step is a card word, or ("gesture", name, options), or
# ("noise",). Half arrows: (handedness, orientation of the shaft in degrees).
SCRIPTS: tuple[tuple[str, tuple[object, ...], str], ...] = (
    ("Fig. 1, the 2 drawn", ("4", "REPEAT", "9", "0", "ANGLE", ("gesture", "two"), "DURATION", "TURN_LEFT",
                             "MOVE_FORWARD", "END", "EXECUTE"),
     "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE"),
    ("5 REPEAT, the 5 drawn", (("gesture", "five"), "REPEAT", "HOVER", "MOVE_FORWARD", "END", "EXECUTE"),
     "5 REPEAT HOVER MOVE_FORWARD END EXECUTE"),
    ("DELETE hourglass corrects a card", ("3", "REPEAT", "MOVE_FORWARD", "TURN_RIGHT", ("gesture", "hourglass"),
                                          "HOVER", "END", "EXECUTE"),
     "3 REPEAT MOVE_FORWARD HOVER END EXECUTE"),
    ("a stray non-gesture between cards", ("2", "DURATION", "HOVER", ("noise",), "MOVE_FORWARD", "EXECUTE"),
     "2 DURATION HOVER MOVE_FORWARD EXECUTE"),
    ("a left turn from a half arrow", (("gesture", "half_arrow", ("left", 90.0)), "MOVE_FORWARD", "EXECUTE"),
     "9 0 ANGLE TURN_LEFT MOVE_FORWARD EXECUTE"),
    ("a right turn from a half arrow", ("MOVE_FORWARD", ("gesture", "half_arrow", ("right", 45.0)), "EXECUTE"),
     "MOVE_FORWARD 4 5 ANGLE TURN_RIGHT EXECUTE"),
    ("2 5 drawn as a duration", (("gesture", "two"), ("gesture", "five"), "DURATION", "HOVER", "EXECUTE"),
     "2 5 DURATION HOVER EXECUTE"),
)  # fmt: skip

Drawer = Callable[[str, object], Observation]  # (gesture or "_noise", options) -> observation from t = 0


def family_drawer(family: str, seed: int, stream: int = 0) -> Drawer:
    """A diver of ``family``; ``stream`` > 0: the same diver, other drawings."""
    rng = np.random.default_rng([seed, sum(map(ord, family))])
    tr = family_traits(family, rng)
    bias = family_biases(tr, rng)
    if stream:
        rng = np.random.default_rng([seed, sum(map(ord, family)), stream])
    count = [0]

    def draw(what: str, opts: object) -> Observation:
        if what == "_noise":
            count[0] += 1
            return draw_family_noise(FAMILY_NOISE[count[0] % len(FAMILY_NOISE)], tr, rng)
        if what == "half_arrow":
            hand, orient = opts  # type: ignore[misc]
            rot = float(orient) - (180.0 if hand == "right" else 0.0)
            return draw_family_gesture(what, tr, rng, bias[what], handedness=hand, rotation_deg=rot)
        return draw_family_gesture(what, tr, rng, bias[what])

    return draw


def classic_drawer(index: int, seed: int, stream: int = 0) -> Drawer:
    """A diver of the old simulator; ``stream`` > 0: the same diver, other drawings."""
    rng = np.random.default_rng([seed, index])
    diver = SimulatedDiver.random(rng, f"diver{index}")
    if stream:
        rng = np.random.default_rng([seed, index, stream])

    def draw(what: str, opts: object) -> Observation:
        if what == "_noise":
            return simulate_noise(rng, diver).observation
        if what == "half_arrow":
            hand, orient = opts  # type: ignore[misc]
            rot = float(orient) - (180.0 if hand == "right" else 0.0)
            return simulate(what, rng, diver, handedness=hand, rotation_deg=rot).observation
        return simulate(what, rng, diver).observation

    return draw


def _what(step: object) -> tuple[str, object]:
    """What a drawing step draws: (gesture or "_noise", its options)."""
    kind, *rest = step  # type: ignore[misc]
    return ("_noise" if kind == "noise" else rest[0]), (rest[1] if len(rest) > 1 else None)


def drawings(steps: tuple[object, ...], draw: Drawer) -> list[Observation]:
    """Each drawing step of ``steps`` (gestures and non-gestures) drawn once by ``draw``."""
    return [draw(*_what(step)) for step in steps if not isinstance(step, str)]


def _at(obs: Observation, t0: float) -> Observation:
    return Observation(points=obs.points + np.array([t0, 0, 0, 0]), side=obs.side)


def write_journal(
    path: Path,
    steps: tuple[object, ...],
    drawn: list[Observation] | None,
    redraw: tuple[Drawer, Callable[[Observation], bool]] | None = None,
) -> None:
    """A journal of ``steps``, its drawing steps shown as ``drawn`` (:func:`drawings`, in
    order); with ``drawn`` None, gestures are shown as the cards they mean.

    ``redraw`` (drawer, refused): the diver watches the feedback and, when it says a gesture
    was not recognised (``refused(observation)``), draws it once more with that drawer; a
    non-gesture is never redrawn, the diver meant nothing by it."""
    shown = iter(drawn or ())
    t = 0.0
    with Journal(path) as jr:
        jr.header(source="benchmarks/programs.py")
        for step in steps:
            if isinstance(step, str):
                t += 1.0
                jr.event(CardEvent(t=t, token=step, since=t - 0.3))
                continue
            kind, *rest = step  # type: ignore[misc]
            if drawn is None:
                if kind == "noise":
                    continue
                name = rest[0]
                words = {"two": ["2"], "five": ["5"], "hourglass": ["DELETE"]}.get(name)
                if words is None:
                    hand, orient = rest[1]
                    words = [*str(int(orient)), "ANGLE", "TURN_LEFT" if hand == "left" else "TURN_RIGHT"]
                for w in words:
                    t += 1.0
                    jr.event(CardEvent(t=t, token=w, since=t - 0.3))
                continue
            obs = _at(next(shown), t + 1.0)
            for attempt in (1, 2):
                t_end = float(obs.points[:, 0].max())
                jr.event(GestureEvent(t=t_end, t_start=t + 1.0, observation=obs))
                t = t_end
                if attempt == 2 or redraw is None or kind == "noise" or not redraw[1](obs):
                    break
                obs = _at(redraw[0](*_what(step)), t + 1.0)
        jr.write({"type": "end", "t": t + 1.0, "frames": 0})


def _actions(trace: Path) -> list[tuple[str, tuple[tuple[str, float], ...]]]:
    out = []
    for rec in read_trace(trace):
        if "action" in rec:
            params = rec.get("params") or {}
            out.append((str(rec["action"]), tuple(sorted((k, round(float(v), 6)) for k, v in params.items()))))
    return out


def run(db: GestureDatabase, divers: int) -> dict[str, dict[str, int]]:
    drawers = _drawers(divers)
    tally: dict[str, dict[str, int]] = {}
    with tempfile.TemporaryDirectory(prefix="robochat-programs-") as tmp:
        root = Path(tmp)
        wanted: dict[str, list[tuple[str, tuple[tuple[str, float], ...]]]] = {}
        for name, steps, _text in SCRIPTS:
            write_journal(root / "cards.jsonl", steps, None)
            replay(root / "cards.jsonl", database=db, trace=root / "cards.trace", grammar=False)
            wanted[name] = _actions(root / "cards.trace")
        rec = Recognizer(db)

        def refused(obs: Observation) -> bool:
            return not rec.recognize(obs)

        # The redrawn journal holds the same first drawings as the plain one; a refused gesture
        # is followed by another drawing by the same diver (another stream of drawings).
        for (pop, draw), (_p, draw_again) in zip(drawers, _drawers(divers, stream=1), strict=True):
            for name, steps, _text in SCRIPTS:
                first = drawings(steps, draw)
                for mode, judge in (("plain", None), ("redrawn", (draw_again, refused))):
                    write_journal(root / "j.jsonl", steps, first, judge)
                    for grammar in (False, True) if mode == "plain" else (False,):
                        replay(root / "j.jsonl", database=db, trace=root / "t.jsonl", grammar=grammar)
                        ok = _actions(root / "t.jsonl") == wanted[name]
                        col = "grammar" if grammar else mode
                        for key in (f"{pop}|{col}", f"{name}|{col}"):
                            row = tally.setdefault(key, {"n": 0, "ok": 0})
                            row["n"] += 1
                            row["ok"] += ok
    return tally


def _drawers(divers: int, stream: int = 0) -> list[tuple[str, Drawer]]:
    out: list[tuple[str, Drawer]] = []
    for fam in TEST_FAMILIES:
        for k in range(divers):
            out.append(("test families", family_drawer(fam, 100 + k, stream)))
    for k in range(divers):
        out.append(("old simulator", classic_drawer(k, 3, stream)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", help="database (default: the shipped one)")
    ap.add_argument("--divers", type=int, default=4, help="divers per test family (and of the old simulator)")
    add_write_option(ap)
    args = ap.parse_args(argv)
    db = GestureDatabase.load(args.db) if args.db else default_database()
    tally = run(db, args.divers)
    rows = []
    cols = ("plain", "grammar", "redrawn")
    for label in ["test families", "old simulator"] + [name for name, _s, _t in SCRIPTS]:
        got = [tally.get(f"{label}|{c}") for c in cols]
        if all(got):
            rows.append([label, got[0]["n"], *(f"{100 * g['ok'] / g['n']:.1f} %" for g in got)])  # type: ignore[index]
    n = sum(tally[f"{p}|plain"]["n"] for p in ("test families", "old simulator"))
    ok = [sum(tally[f"{p}|{c}"]["ok"] for p in ("test families", "old simulator")) for c in cols]
    rows.insert(2, ["all", n, *(f"{100 * k / n:.1f} %" for k in ok)])
    body = markdown_table(["programs dictated by", "programs", "run exactly as meant", "with grammar-aware choice",
                           "the diver redraws a refused gesture once"], rows)  # fmt: skip
    body += "\n\nScripts: " + "; ".join(f"{name} (`{text}`)" for name, _s, text in SCRIPTS) + "."
    body += (
        " Last column: the same divers, each gesture the feedback refuses drawn once more (a new"
        " drawing), as a diver does on seeing it; without grammar-aware choice. The target is"
        " judged on the first column."
    )
    where = machine()  # one reading of the load for the printed and the written copy
    print(f"Machine: {where}\n\n{body}")
    if args.write:
        write_section(
            "programs",
            "Whole programs dictated by divers the database never saw",
            command=invocation(argv),
            machine=where,
            body=body,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
