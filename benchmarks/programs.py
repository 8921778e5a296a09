"""Whole programs dictated by divers the database never saw, who read the robot's answers (issues 11, 21).

    python benchmarks/programs.py [--db DB.json] [--divers 4] [--write]

Each held-out diver (families of ``robochat.gestures.sim.families.TEST_FAMILIES``, which no
training used, seeds 100 on; and the old simulator's divers of seed 3) dictates each script
below live, in a closed loop (:func:`dictate`): it reads the robot's signals and redraws,
deletes or gives up, with 0, 1 or 2 redraws allowed. Each session is journalled and the
journal replayed (``robochat.live.replay``, as ``robochat replay J --trace T``). A program
runs as meant when its trace holds exactly the intended actions and parameters (those of the
same program shown on cards alone), runs WRONG when it holds others (the figure that must be
0), and is not run when it holds none.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, write_section  # noqa: E402

from robochat.gestures import Vocabulary, default_database, default_vocabulary  # noqa: E402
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
from robochat.interpreter import Session, Signal, SignalEvent  # noqa: E402
from robochat.interpreter.trace import TraceWriter, read_trace  # noqa: E402
from robochat.live.feedback import CardEvent, GestureEvent, TokenEvent  # noqa: E402
from robochat.live.journal import Journal  # noqa: E402
from robochat.live.replay import replay  # noqa: E402
from robochat.live.stream import TokenStream  # noqa: E402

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


def meant_words(step: object) -> list[str]:
    """The tokens a gesture step means (its cards)."""
    _kind, name, *opts = step  # type: ignore[misc]
    words = {"two": ["2"], "five": ["5"], "hourglass": ["DELETE"]}.get(name)
    if words is None:
        hand, orient = opts[0]
        words = [*str(int(orient)), "ANGLE", "TURN_LEFT" if hand == "left" else "TURN_RIGHT"]
    return words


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
                for w in meant_words(step):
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


@dataclass
class Outcome:
    """One closed-loop program: the actions the robot ran, the source seconds it took."""

    actions: list[tuple[str, tuple[tuple[str, float], ...]]]
    seconds: float


def dictate(
    steps: tuple[object, ...],
    first: list[Observation],
    again: dict[tuple[int, int], Observation],
    redraws: int,
    rec: Recognizer,
    vocab: Vocabulary,
    folder: Path,
    meant: tuple[int, float],
    confirm: bool = False,
    attentive: bool = True,
) -> Outcome:
    """A diver who reads the robot's signals (issue 21) dictates ``steps`` live.

    Its drawings are ``first`` (in order), then, for the k-th redraw of its i-th drawing step,
    ``again[i, k]``. After each input it reads the last signal: NOT UNDERSTOOD or WHICH ONE
    after a gesture it meant -> it redraws while it has ``redraws`` left,
    else CLEAR and it gives the program up; ACCEPTED with other tokens than it meant (a
    misread; the signal says what was taken) -> the DELETE card (which takes back the whole
    gesture), then a redraw the same way; after a stray movement it meant nothing by -> the
    DELETE card when a hole opened; NOT UNDERSTOOD or HELD after a card -> CLEAR, given up.
    With ``confirm`` the robot reads each program back (``--confirm``): the diver shows OK when
    the summary is ``meant`` (the actions and seconds it meant), else CLEAR.
    Not ``attentive``, the diver reads no signal but READY: it never redraws nor deletes, shows
    every card, and when the robot reads back the program without a hole after EXECUTE, shows
    OK when that is what it meant (actions and seconds), else CLEAR.
    The session is journalled, and the journal replayed with ``--trace`` as
    ``robochat replay`` does: the actions are those of the replay's trace (which must match
    the live session's)."""
    journal, live_trace, trace = folder / "j.jsonl", folder / "live.jsonl", folder / "t.jsonl"
    session = Session(trace=TraceWriter(live_trace))
    stream = TokenStream(session, confirm=CONFIRM if confirm else None)
    jr = Journal(journal)
    jr.header(source="benchmarks/programs.py (closed loop)", confirm=stream.confirm)
    stream.subscribe(jr.event, first=True)
    shown = iter(first)
    t = 0.0

    def answer(since: int) -> Signal | None:
        sigs = [e.signal for e in stream.events[since:] if isinstance(e, SignalEvent)]
        return sigs[-1] if sigs else None

    def card(word: str) -> Signal | None:
        nonlocal t
        t += 1.0
        n = len(stream.events)
        stream.card(t, word, -1, t - 0.3)
        return answer(n)

    def gesture(obs: Observation) -> tuple[Signal | None, list[str]]:
        """The robot's answer, and the tokens it took from the gesture."""
        nonlocal t
        obs = _at(obs, t + 1.0)
        t_end = float(obs.points[:, 0].max())
        result = rec.recognize(obs)
        n = len(stream.events)
        stream.gesture(t_end, t + 1.0, obs, result, tuple(vocab.tokens_for(result)) if result else ())
        t = t_end
        took = [e.token for e in stream.events[n:] if isinstance(e, TokenEvent) and e.accepted]
        return answer(n), took

    def summary(program: object) -> tuple[int, float]:
        plan = session.plan(program)  # type: ignore[arg-type]
        return len(plan), plan.duration

    drawn = 0
    for step in steps:
        if isinstance(step, str):
            got = card(step)
            if not attentive:
                without = stream.without
                if without is not None:
                    card("OK" if summary(without) == meant else "CLEAR")
                elif got is Signal.NOT_UNDERSTOOD:
                    card("CLEAR")
                    break
                continue
            if got in (Signal.NOT_UNDERSTOOD, Signal.HELD):
                card("CLEAR")  # given up: the rest is not shown
                break
            read_back = stream.awaiting
            if read_back is not None and confirm:
                card("OK" if summary(read_back) == meant else "CLEAR")
            continue
        what, _opts = _what(step)
        got, took = gesture(next(shown))
        drawn += 1
        if not attentive:
            continue
        if what == "_noise":
            if stream.hole is not None:
                card("DELETE")
            continue
        tries = 0
        while tries < redraws:
            if got is Signal.ACCEPTED and took != meant_words(step):
                card("DELETE")  # misread: the robot says what it took, and the diver takes it back
            elif got not in (Signal.NOT_UNDERSTOOD, Signal.WHICH_ONE):
                break
            tries += 1
            got, took = gesture(again[drawn - 1, tries])
        if got is Signal.ACCEPTED and took != meant_words(step):
            card("DELETE")
            got = Signal.NOT_UNDERSTOOD
        if got in (Signal.NOT_UNDERSTOOD, Signal.WHICH_ONE, Signal.HELD):
            card("CLEAR")
            break
    jr.write({"type": "end", "t": t + 1.0, "frames": 0})
    stream.finish(t + 1.0)
    session.close()
    jr.close()
    replay(journal, database=rec.database, trace=trace, grammar=False)
    got_actions = _actions(trace)
    if got_actions != _actions(live_trace):
        raise AssertionError(f"{journal}: the replay ran other actions than the live session")
    return Outcome(got_actions, t + 1.0)


REDRAWS = (0, 1, 2)
#: Seconds the read-back waits (``--confirm``): the diver answers at once.
CONFIRM = 20.0


def run(db: GestureDatabase, divers: int) -> dict[str, dict[str, float]]:
    """Per (population or script, redraws): programs, as meant, wrong, not run, extra seconds."""
    vocab = default_vocabulary()
    rec = Recognizer(db)
    tally: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="robochat-programs-") as tmp:
        root = Path(tmp)
        wanted: dict[str, list[tuple[str, tuple[tuple[str, float], ...]]]] = {}
        meant: dict[str, tuple[int, float]] = {}
        for name, steps, text in SCRIPTS:
            plan = Session().plan(text)
            meant[name] = (len(plan), plan.duration)
            write_journal(root / "cards.jsonl", steps, None)
            replay(root / "cards.jsonl", database=db, trace=root / "cards.trace", grammar=False)
            wanted[name] = _actions(root / "cards.trace")
        streams = [_drawers(divers, stream=k) for k in (0, 1, 2)]
        for (pop, draw), *others in zip(*streams, strict=True):
            for name, steps, _text in SCRIPTS:
                first = drawings(steps, draw)
                # Drawn once, whatever is used: each redraw column sees the same drawings.
                again = {(i, k): obs for k, (_p, d) in enumerate(others, start=1)
                         for i, obs in enumerate(drawings(steps, d))}  # fmt: skip
                base = None
                modes = [(m, r) for m in ("", "confirm") for r in REDRAWS] + [("inattentive", 0)]
                for mode, redraws in modes:
                    out = dictate(steps, first, again, redraws, rec, vocab, root, meant[name],
                                  confirm=mode == "confirm", attentive=mode != "inattentive")  # fmt: skip
                    base = out.seconds if base is None else base
                    verdict = "ok" if out.actions == wanted[name] else ("none" if not out.actions else "wrong")
                    col = f"{redraws}{mode and ' ' + mode}"
                    keys = [f"{pop}|{col}", f"{name}|{col}", f"all|{col}"] if mode != "confirm" else [f"all|{col}"]
                    for key in keys:
                        row = tally.setdefault(key, {"n": 0, "ok": 0, "wrong": 0, "none": 0, "extra": 0.0})
                        row["n"] += 1
                        row[verdict] += 1
                        row["extra"] += out.seconds - base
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

    def cells(row: dict[str, float]) -> list[object]:
        n = int(row["n"])
        return [n, f"{100 * row['ok'] / n:.1f} %", int(row["wrong"]), int(row["none"]), f"{row['extra'] / n:.1f}"]

    def label(r: int) -> str:
        return f"{r} redraw{'s' if r != 1 else ''}"

    rows = [[f"all, {label(r)}", *cells(tally[f"all|{r}"])] for r in REDRAWS]
    rows += [[f"all, {label(r)}, --confirm", *cells(tally[f"all|{r} confirm"])] for r in REDRAWS]
    rows += [["all, a diver who reads only READY", *cells(tally["all|0 inattentive"])]]
    for who in ["test families", "old simulator"] + [name for name, _s, _t in SCRIPTS]:
        for r in REDRAWS:
            got = tally.get(f"{who}|{r}")
            if got:
                rows.append([f"{who}, {label(r)}", *cells(got)])
        got = tally.get(f"{who}|0 inattentive")
        if got:
            rows.append([f"{who}, a diver who reads only READY", *cells(got)])
    body = markdown_table(["programs dictated by, redraws allowed", "programs", "run as meant", "run WRONG",
                           "not run", "mean extra s per program"], rows)  # fmt: skip
    body += "\n\nScripts: " + "; ".join(f"{name} (`{text}`)" for name, _s, text in SCRIPTS) + "."
    body += (
        " The diver reads the robot's signals (docs/dialogue.md): it redraws a gesture answered NOT"
        " UNDERSTOOD or WHICH ONE, or ACCEPTED with other tokens than it meant (after the DELETE card,"
        " which takes back the whole gesture), up to the redraws allowed (new drawings of the same diver), shows"
        " the DELETE card when a stray movement of its own left a hole, and shows CLEAR and gives"
        " the program up when it is out of redraws or a card is answered NOT UNDERSTOOD or HELD."
        " Each session is a journal, replayed with `--trace` as `robochat replay` does; the actions"
        " of the trace are compared with those of the same program shown on cards alone. Extra"
        " seconds: the session's source time over that of the same diver and script with 0 redraws"
        " (what its redraws cost). With `--confirm` the robot reads each program back (actions,"
        " seconds) and the diver shows OK when that is what it meant, else CLEAR; its rows count the"
        " OK card's second in the extra seconds. Rows by population and script: without `--confirm`."
        " A diver who reads only READY never redraws nor deletes and shows every card; when EXECUTE is"
        " held and the robot reads back the program without the hole, it shows OK if that is what it"
        " meant (actions, seconds), else CLEAR: its stray movements must not block, and a refused"
        " gesture of its must never run wrong (extra seconds: over the attentive diver's, 0 redraws)."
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
