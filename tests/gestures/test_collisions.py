"""Issue 24 item 4: which of a diver's gestures collide (`robochat gestures check DB [DIR]`)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from robochat.cli import main
from robochat.errors import InputError
from robochat.gestures import GestureDatabase, Recognizer, write_csv
from robochat.gestures.sim.families import family_samples
from robochat.gestures.training.collisions import (
    WARN,
    Closeness,
    check_collisions,
    enrolled_source,
    render_collisions,
)
from robochat.gestures.training.enrol import enrol


@pytest.fixture(scope="module")
def diver() -> list:  # type: ignore[type-arg]
    """One diver of a test family: 2 samples a gesture, 1 non-gesture."""
    return family_samples(("pauses",), divers=1, per_gesture=2, noise=1, seed=9)


def _enrolment(samples: list) -> list:  # type: ignore[type-arg]
    return [(s.gesture, f"{s.gesture}/{s.path.name}", s.observation) for s in samples]


def _write(samples: list, root: Path) -> Path:  # type: ignore[type-arg]
    for s in samples:
        write_csv(s.observation, root / s.gesture / s.path.name)
    return root


def test_the_margin_is_the_rival_over_the_own_distance(small, diver) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    samples = _enrolment(diver)
    report = check_collisions(db, samples)
    rec = Recognizer(db, threshold=math.inf, max_ratio=math.inf)
    by = {m.source: m for m in report.samples}
    for g, source, obs in samples:
        if g.startswith("_"):
            assert source not in by  # non-gestures are not measured
            continue
        scores = rec.recognize(obs).scores
        m = by[source]
        assert m.own == pytest.approx(scores[g])
        rival = min((h for h in db.gestures if h != g), key=lambda h: scores[h])
        assert m.rival == rival
        assert m.margin == pytest.approx(scores[rival] / scores[g])
    # A pair's margin is the least of both gestures' samples' margins to the other.
    for p in report.pairs:
        got = [m.margin_to(p.second) for m in report.samples if m.gesture == p.first]
        got += [m.margin_to(p.first) for m in report.samples if m.gesture == p.second]
        assert p.margin == pytest.approx(min(got))
        assert p.samples == len(got)
        assert p.under == sum(v < WARN for v in got)
    assert [p.margin for p in report.pairs] == sorted(p.margin for p in report.pairs)
    assert len(report.pairs) == len(db.gestures) * (len(db.gestures) - 1) // 2


def test_a_gesture_drawn_as_another_collides(small, diver) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    squares = [s for s in diver if s.gesture == "square"]
    # The diver's "triangles" are squares: the pair must collide, the square named first or second.
    samples = _enrolment(squares) + [("triangle", f"triangle/{s.path.name}", s.observation) for s in squares]
    report = check_collisions(db, samples)
    top = report.pairs[0]
    assert {top.first, top.second} == {"triangle", "square"}
    assert top.closeness is Closeness.COLLIDES and top.margin <= 1.0
    assert top in report.flagged
    text = render_collisions(report)
    assert "triangle and your square collide" in text or "square and your triangle collide" in text
    assert f"{top.margin:.2f}x apart" in text and "re-enrol" in text
    assert "hourglass" in text  # no sample of it: not measured


def test_an_enrolled_sample_is_left_out_of_its_own_distance(small, diver) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    samples = _enrolment(diver)
    mine = enrol(db, samples, diver="me")
    assert all(enrolled_source(r) for r in mine.references[len(db.references) :])
    report = check_collisions(mine, samples)
    # Left in, every enrolled sample would match its own reference exactly (an infinite margin).
    assert all(0 < m.own < math.inf for m in report.samples)
    refs = check_collisions(mine)  # the enrolled references, each left out in turn
    assert refs.measured_from == "enrolled references"
    assert {m.source for m in refs.samples} == {r.source for r in mine.references if enrolled_source(r)}
    assert all(m.own > 0 for m in refs.samples)
    assert check_collisions(db).measured_from == "references"
    assert "collisions" in mine.meta["enrolment"]


def test_bad_input_is_an_input_error(small, diver) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    with pytest.raises(InputError, match="circle"):
        check_collisions(db, [("circle", "circle/01.csv", diver[0].observation)])
    with pytest.raises(InputError, match="only non-gestures"):
        check_collisions(db, [("_noise", "_noise/01.csv", diver[0].observation)])
    one = replace(db, references=db.by_gesture("square"), gestures=("square",))
    with pytest.raises(InputError, match="nothing to tell apart"):
        check_collisions(one)


def test_check_cli(small, diver, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    path = tmp_path / "db.json"
    db.save(path)
    folder = _write(diver, tmp_path / "me")
    assert main(["gestures", "check", str(path), str(folder), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"warn", "measured_from", "flagged", "pairs", "samples", "unmeasured"} <= set(out)
    assert out["measured_from"] == "samples" and len(out["pairs"]) == 15
    assert {"first", "second", "margin", "closeness", "sample", "samples", "under_warn"} <= set(out["pairs"][0])
    assert main(["gestures", "check", str(path), str(folder)]) == 0
    text = capsys.readouterr().out
    assert "x apart" in text
    assert main(["gestures", "check", str(path)]) == 0
    text = capsys.readouterr().out
    assert "the database's references" in text and "give the folder of samples" in text


def test_enrol_cli_reports_the_collisions(small, diver, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    base = tmp_path / "base.json"
    db.save(base)
    folder = _write(diver, tmp_path / "me")
    capsys.readouterr()
    assert main(["gestures", "enrol", str(folder), "--out", str(tmp_path / "me.json"), "--db", str(base)]) == 0
    out = capsys.readouterr().out
    mine = GestureDatabase.load(tmp_path / "me.json")
    flagged = mine.meta["enrolment"]["collisions"]
    # The printed report is the one recorded: each flagged pair named with its margin.
    for p in flagged[:5]:
        assert f"{p['first'].replace('_', ' ')} and your {p['second'].replace('_', ' ')}" in out
        assert f"{p['margin']:.2f}x apart" in out
    if not flagged:
        assert "no gestures collide" in out
    assert main(["gestures", "check", str(tmp_path / "me.json"), str(folder), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)["flagged"]
    assert [(p["first"], p["second"]) for p in again] == [(p["first"], p["second"]) for p in flagged]


def test_check_cli_errors(small, diver, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    path = tmp_path / "db.json"
    db.save(path)
    capsys.readouterr()
    assert main(["gestures", "check"]) == 2  # usage
    assert main(["gestures", "check", str(tmp_path / "no.json")]) == 2
    assert "no.json: no such gesture database" in capsys.readouterr().err
    assert main(["gestures", "check", str(path), str(tmp_path / "missing")]) == 2
    assert "missing: not a folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["gestures", "check", str(path), str(tmp_path / "empty")]) == 2
    assert "no samples" in capsys.readouterr().err
    bad = tmp_path / "bad" / "square"
    bad.mkdir(parents=True)
    (bad / "01.csv").write_text("t,marker,x,y\n0,0,1,nope\n")
    assert main(["gestures", "check", str(path), str(tmp_path / "bad")]) == 1
    assert "01.csv" in capsys.readouterr().err
    write_csv(diver[0].observation, tmp_path / "odd" / "circle" / "01.csv")
    assert main(["gestures", "check", str(path), str(tmp_path / "odd")]) == 1
    assert "circle" in capsys.readouterr().err
    (tmp_path / "empty.json").write_text("")
    assert main(["gestures", "check", str(tmp_path / "empty.json")]) == 1
    assert "empty.json" in capsys.readouterr().err
    (tmp_path / "norefs.json").write_text(json.dumps({**db.to_json(), "references": []}))
    assert main(["gestures", "check", str(tmp_path / "norefs.json")]) == 1
    err = capsys.readouterr().err
    assert "norefs.json" in err and "references" in err and "Traceback" not in err


def test_real_pen_strokes_keep_triangles_and_rectangles_apart(datasets: Path, tmp_path: Path) -> None:
    import shutil

    from robochat.gestures import default_database, iter_dataset
    from robochat.gestures.data.importers import import_dollar_xml
    from robochat.gestures.training.corpus import PEN_RENAME, dollar_logs

    # An unseen person's pen triangles and rectangles (subject s05, never trained on).
    src = next(p for p in dollar_logs(datasets).iterdir() if p.name.split(" ")[0] == "s05") / "medium"
    for name in ("triangle01", "triangle04", "triangle07", "rectangle01", "rectangle04", "rectangle07"):
        (tmp_path / "xml").mkdir(exist_ok=True)
        shutil.copy(src / f"{name}.xml", tmp_path / "xml")
    import_dollar_xml(tmp_path / "xml", tmp_path / "csv")
    samples = [(PEN_RENAME[s.gesture], str(s.path), s.observation) for s in iter_dataset(tmp_path / "csv")]
    assert len(samples) == 6
    report = check_collisions(default_database(), samples)
    pair = next(p for p in report.pairs if {p.first, p.second} == {"triangle", "square"})
    assert pair.margin > 1.0 and pair.samples == 6
    assert set(report.unmeasured) == {"hourglass", "half_arrow", "two", "five"}
