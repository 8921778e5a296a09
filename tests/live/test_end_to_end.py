"""End to end on rendered diver scenes: video -> markers -> cards and gestures -> program -> robot."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from robochat.cli import main
from robochat.gestures.sim.simulate import simulate
from robochat.gestures.training import train_database
from robochat.interpreter import read_trace
from robochat.language import parse_program
from robochat.live.camera import watch
from robochat.live.demo import FIG1, fig1_script
from robochat.live.feedback import to_json
from robochat.live.replay import replay
from robochat.vision.render import CardShot, GestureShot, Script


@pytest.fixture(scope="module")
def fig1(scenes, shipped_database, tmp_path_factory):
    scene = scenes.get("fig1", fig1_script())
    out = tmp_path_factory.mktemp("fig1")
    res = watch(scene.path, database=shipped_database, trace=out / "trace.jsonl", journal=out / "journal.jsonl")
    return scene, res, out


def test_fig1_scene_yields_exactly_the_fig1_program(fig1) -> None:
    scene, res, _ = fig1
    assert list(res.programs) == [parse_program(FIG1)]
    gestures = res.of("gesture")
    assert [g.gesture for g in gestures] == ["two"]
    assert [e.token for e in res.of("token") if e.source == "gesture"] == ["2"]
    assert all(e.accepted for e in res.of("token"))


def test_fig1_robot_swims_the_square_back_to_the_start(fig1) -> None:
    _, res, out = fig1
    trace = read_trace(out / "trace.jsonl")
    assert [r["action"] for r in trace] == ["TURN_LEFT", "MOVE_FORWARD"] * 4
    corners = {(round(r["pose"]["x"], 6), round(r["pose"]["y"], 6)) for r in trace}
    assert corners == {(0.0, 0.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 0.0)}
    assert math.hypot(res.pose.x, res.pose.y) < 1e-6
    # On the video's clock: the program starts when EXECUTE was counted.
    execute = [e for e in res.of("token") if e.token == "EXECUTE"][0]
    assert trace[0]["t_start"] == pytest.approx(execute.t)
    assert trace[-1]["t_end"] == pytest.approx(execute.t + 16.0)


def test_journal_records_and_replay_reproduces_the_program(fig1, shipped_database, tmp_path) -> None:
    _, res, out = fig1
    lines = (out / "journal.jsonl").read_text().splitlines()
    records = [json.loads(x) for x in lines]
    assert records[0]["type"] == "session"
    kinds = [r["type"] for r in records]
    for kind in ("card", "gesture", "token", "program", "action", "end"):
        assert kind in kinds
    gesture = next(r for r in records if r["type"] == "gesture")
    assert len(gesture["observation"]["points"]) > 10 and gesture["observation"]["side"]
    again = replay(out / "journal.jsonl", database=shipped_database, trace=tmp_path / "t.jsonl")
    assert list(again.programs) == list(res.programs)
    assert read_trace(tmp_path / "t.jsonl") == read_trace(out / "trace.jsonl")
    # Replayed with another database (one that knows no digits), the gesture is recognised anew.
    rng = np.random.default_rng(0)
    shapes = ("triangle", "square", "hourglass")
    no_digits = train_database({g: [simulate(g, rng, clean=True).observation for _ in range(2)] for g in shapes})
    other = replay(out / "journal.jsonl", database=no_digits)
    assert [g.gesture for g in other.of("gesture")] != ["two"]
    assert list(other.programs) != list(res.programs)


@pytest.mark.slow
def test_journal_lines_are_on_disk_while_the_session_runs(scenes, database, tmp_path) -> None:
    scene = scenes.get("fig1", fig1_script())
    journal = tmp_path / "j.jsonl"
    on_disk: list[bool] = []

    def check(ev) -> None:
        # When anyone hears of an event, its record is already in the file (flushed, not buffered).
        last = json.loads(journal.read_text().splitlines()[-1])
        on_disk.append(last == json.loads(json.dumps(to_json(ev))))

    res = watch(scene.path, database=database, journal=journal, on_event=check)
    assert len(on_disk) == len(res.events) > 20 and all(on_disk)


@pytest.mark.slow
def test_estop_card_cuts_the_program_at_the_source_time(scenes, database, tmp_path) -> None:
    script = Script().cards("9 DURATION MOVE_FORWARD EXECUTE").pause(2.0).cards("ESTOP")
    scene = scenes.get("estop", script)
    res = watch(scene.path, database=database, trace=tmp_path / "t.jsonl")
    execute = next(e for e in res.of("token") if e.token == "EXECUTE")
    stop = res.of("estop")[0]
    shot = next(s for s in scene.shots if isinstance(s, CardShot) and s.token == "ESTOP")
    # ESTOP counts on its first visible frame (no hold), within two frames of being raised.
    assert shot.t <= stop.t <= shot.t + 2 / scene.fps + 1e-9
    trace = read_trace(tmp_path / "t.jsonl")
    assert len(trace) == 1 and trace[0]["action"] == "MOVE_FORWARD"
    assert trace[0]["t_start"] == pytest.approx(execute.t)
    assert trace[0]["t_end"] == pytest.approx(stop.t)  # cut at exactly the ESTOP frame's time
    assert trace[0]["pose"]["x"] == pytest.approx(0.5 * (stop.t - execute.t))  # default speed 0.5 m/s
    assert [p.status for p in res.of("program")] == ["running", "estopped"]
    # The same on every run.
    again = watch(scene.path, database=database, trace=tmp_path / "t2.jsonl")
    assert read_trace(tmp_path / "t2.jsonl") == trace and again.of("estop")[0].t == stop.t


@pytest.mark.slow
def test_delete_and_clear_from_cards(scenes, database) -> None:
    script = Script().cards("7 CLEAR 2 REPEAT 5 DELETE 9 0 ANGLE TURN_LEFT END EXECUTE")
    res = watch(scenes.get("editing", script).path, database=database)
    assert list(res.programs) == [parse_program("2 REPEAT 9 0 ANGLE TURN_LEFT END EXECUTE")]
    assert res.pose.heading == pytest.approx(180.0)


@pytest.mark.slow
def test_repeated_card_must_leave_the_view_to_count_twice(scenes, database) -> None:
    script = Script().cards("4 4 DURATION HOVER EXECUTE")
    res = watch(scenes.get("four-four", script).path, database=database)
    assert list(res.programs) == [parse_program("4 4 DURATION HOVER EXECUTE")]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["spiral", "scribble"])
def test_a_stray_non_gesture_between_cards_does_not_block_the_program(scenes, shipped_database, kind) -> None:
    # Ignored, or a hole: then EXECUTE is held, the robot reads back the program without it
    # (READY) and the diver's OK runs it. Either way the stray changes nothing.
    script = Script().cards("3 DURATION").noise(kind).cards("HOVER EXECUTE OK")
    scene = scenes.get(f"noise-{kind}", script)
    assert any(isinstance(s, GestureShot) for s in scene.shots)
    res = watch(scene.path, database=shipped_database)
    gestures = res.of("gesture")
    assert len(gestures) == 1 and gestures[0].gesture is None and gestures[0].reason
    assert list(res.programs) == [parse_program("3 DURATION HOVER EXECUTE")]


def test_corrupt_video_exits_2(tmp_path, capsys) -> None:
    bad = tmp_path / "broken.avi"
    bad.write_bytes(b"RIFF\x00\x00\x00\x00AVI LIST" + bytes(range(256)) * 8)
    assert main(["watch", str(bad)]) == 2
    assert "broken.avi" in capsys.readouterr().err
    assert main(["watch", str(tmp_path / "missing.avi")]) == 2


@pytest.mark.slow
def test_watch_cli_writes_annotated_video_trace_and_journal(scenes, database, tmp_path, capsys) -> None:
    scene = scenes.get("four-four", Script().cards("4 4 DURATION HOVER EXECUTE"))
    db = tmp_path / "db.json"
    database.save(db)
    code = main([
        "watch", str(scene.path), "--db", str(db), "--annotate", str(tmp_path / "a.avi"),
        "--trace", str(tmp_path / "t.jsonl"), "--journal", str(tmp_path / "j.jsonl"),
    ])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "program 1 RUNNING" in out and "HOVER" in out
    assert read_trace(tmp_path / "t.jsonl")[0]["params"] == {"duration": 44.0}
    import cv2

    cap = cv2.VideoCapture(str(tmp_path / "a.avi"))
    # Every frame of the scene, then the robot's tail until its 44 s HOVER is done (sped up).
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) > scene.frames


@pytest.mark.slow
def test_image_folder_source(scenes, database, tmp_path: Path) -> None:
    import cv2

    scene = scenes.get("four-four", Script().cards("4 4 DURATION HOVER EXECUTE"))
    cap = cv2.VideoCapture(str(scene.path))
    i = 0
    while True:
        ok, img = cap.read()
        if not ok:
            break
        cv2.imwrite(str(tmp_path / f"{i:04d}.png"), img)
        i += 1
    res = watch(tmp_path, database=database, fps=scene.fps)
    assert list(res.programs) == [parse_program("4 4 DURATION HOVER EXECUTE")]


@pytest.mark.slow
def test_gesture_features_become_command_parameters(scenes, shipped_database) -> None:
    # A half arrow: its handedness picks TURN_LEFT or TURN_RIGHT, its direction the ANGLE (45 deg bins).
    # The shipped references decide by their thresholds here (a database without an acceptance
    # model): what becomes a parameter is under test, not where the model's cut falls for one
    # drawing, which benchmarks/unseen_divers.py measures on many.
    script = (
        Script().cards("2 DURATION")
        .gesture("half_arrow", rotation_deg=45, handedness="left")
        .gesture("half_arrow", rotation_deg=270, handedness="right")
        .cards("EXECUTE")
    )  # fmt: skip
    by_thresholds = dataclasses.replace(shipped_database, acceptance=None)
    res = watch(scenes.get("arrows", script).path, database=by_thresholds)
    assert [g.gesture for g in res.of("gesture")] == ["half_arrow", "half_arrow"]
    assert list(res.programs) == [parse_program("2 DURATION 4 5 ANGLE TURN_LEFT 9 0 ANGLE TURN_RIGHT EXECUTE")]
    assert res.pose.heading % 360 == pytest.approx(315.0)


@pytest.mark.slow
def test_a_stray_movement_the_robot_is_unsure_of_holds_the_program_until_deleted(scenes, shipped_database) -> None:
    # Issue 21: in a rendered scene a scribble between cards is answered "not understood"; the
    # diver who carries on gets nothing run (never a program it did not compose) ...
    script = Script().cards("3 DURATION").noise("scribble").cards("HOVER EXECUTE")
    res = watch(scenes.get("unsure-scribble", script).path, database=shipped_database)
    (g,) = res.of("gesture")
    assert g.verdict == "unsure" and res.programs == ()
    assert [e.token for e in res.of("held")] == ["HOVER", "EXECUTE"]
    # ... and the one who shows the DELETE card gets the program it composed.
    script = Script().cards("3 DURATION").noise("scribble").cards("DELETE HOVER EXECUTE")
    res = watch(scenes.get("unsure-scribble-deleted", script).path, database=shipped_database)
    assert list(res.programs) == [parse_program("3 DURATION HOVER EXECUTE")]
