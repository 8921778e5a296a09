"""``check`` means runnable; ``--json`` on check, plan, tokens, run and markers; bad options exit 2."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from robochat.cli import main

FIG1 = "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE\n"
TOO_FAST = "1 SPEED 2 DURATION MOVE_FORWARD 1 POINT 8 SPEED MOVE_FORWARD\n"


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    out = {}
    for name, text in (("square", FIG1), ("fast", TOO_FAST), ("bad", "4 REPEAT HOVER\n")):
        out[name] = tmp_path / f"{name}.rc"
        out[name].write_text(text)
    return out


def test_check_refuses_what_plan_refuses_with_the_position(files: dict[str, Path], capsys) -> None:
    assert main(["plan", str(files["fast"])]) == 1
    plan_err = capsys.readouterr().err
    assert main(["check", str(files["fast"])]) == 1
    out = capsys.readouterr().out
    assert f"{files['fast']}:1:49: MOVE_FORWARD would move at 1.8 m/s" in out and "max_speed" in out
    assert "\n" + " " * 48 + "^^^^^^^^^^^^" in out
    assert out.splitlines()[0] in plan_err  # the very same error


def test_check_uses_the_profiles_envelope(files: dict[str, Path], tmp_path: Path, capsys) -> None:
    from robochat.language import default_profile

    text = Path(default_profile().path or "").read_text()
    loose = tmp_path / "loose.toml"
    loose.write_text(text.replace("max_speed = 1.5", "max_speed = 2.0"))
    assert main(["check", "--profile", str(loose), str(files["fast"])]) == 0
    assert ": ok (1 program, 2 actions" in capsys.readouterr().out


def test_check_reports_every_file_and_the_worst_code_wins(files: dict[str, Path], tmp_path: Path, capsys) -> None:
    missing = tmp_path / "missing.rc"
    assert main(["check", str(files["square"]), str(missing)]) == 2
    cap = capsys.readouterr()
    assert f"{files['square']}: ok (1 program, 8 actions, 16.00 s)" in cap.out
    assert f"{missing}: no such file" in cap.err
    assert main(["check", str(missing), str(files["bad"]), str(files["square"])]) == 2
    cap = capsys.readouterr()
    assert "never closed" in cap.out and f"{files['square']}: ok" in cap.out
    assert main(["check", str(files["bad"]), str(files["square"])]) == 1
    capsys.readouterr()


def test_check_reads_stdin(monkeypatch, capsys) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO(FIG1))
    assert main(["check", "-"]) == 0
    assert "<stdin>: ok (1 program" in capsys.readouterr().out
    monkeypatch.setattr("sys.stdin", io.StringIO(TOO_FAST))
    assert main(["check", "-"]) == 1
    assert "<stdin>:1:49:" in capsys.readouterr().out


def test_check_json(files: dict[str, Path], tmp_path: Path, capsys) -> None:
    assert main(["check", str(files["square"]), "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert one == {"file": str(files["square"]), "ok": True, "programs": 1, "actions": 8, "duration": 16.0}
    assert main(["check", str(files["square"]), str(files["fast"]), str(tmp_path / "none.rc"), "--json"]) == 2
    many = json.loads(capsys.readouterr().out)
    assert [r["ok"] for r in many] == [True, False, False]
    err = many[1]["error"]
    assert err["kind"] == "envelope" and err["limit"] == "max_speed" and err["value"] == pytest.approx(1.8)
    assert (err["line"], err["column"], err["token"]) == (1, 49, "MOVE_FORWARD")
    assert many[2]["error"]["kind"] == "source"


def test_plan_json_has_the_trace_keys_and_totals(files: dict[str, Path], capsys) -> None:
    assert main(["plan", str(files["square"]), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["totals"] == {"programs": 1, "actions": 8, "duration": 16.0, "max_depth": 0.0, "distance": 4.0}
    planned = out["programs"][0]["planned"]
    assert [a["seq"] for a in planned] == list(range(1, 9))
    assert set(planned[0]) == {"seq", "action", "params", "t_start", "t_end", "pose"}
    assert planned[-1]["pose"] == {"x": 0.0, "y": 0.0, "depth": 0.0, "heading": 0.0}
    assert main(["plan", str(files["square"]), "--json", "--totals"]) == 0
    assert "planned" not in json.loads(capsys.readouterr().out)["programs"][0]


def test_run_json_is_the_only_thing_on_stdout(files: dict[str, Path], tmp_path: Path, capsys) -> None:
    trace = tmp_path / "t.jsonl"
    assert main(["run", str(files["square"]), "--json", "--trace", str(trace)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] and out["status"] == "finished" and out["actions"] == 8 and out["time"] == 16.0
    assert out["ran"][0]["n_done"] == 8 and out["trace"] == str(trace)
    assert out["pose"] == {"x": 0.0, "y": 0.0, "depth": 0.0, "heading": 0.0}


def test_tokens_json(capsys) -> None:
    assert main(["tokens", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert any(a["name"] == "TURN_LEFT" and a["reads"] == ["ANGLE", "DURATION"] for a in out["actions"])
    assert out["envelope"]["max_speed"] == 1.5 and out["limits"]["max_repeat"] == 100
    assert "ESTOP" in out["out_of_band"] and out["digits"][0] == "0"


def test_markers_json_has_no_frame_time_and_bad_options_exit_2(tmp_path: Path, capsys) -> None:
    import cv2
    import numpy as np

    from robochat.vision.markers import marker_image

    page = np.full((300, 300), 255, np.uint8)
    page[90:210, 90:210] = marker_image(7, 120)
    img = tmp_path / "card.png"
    cv2.imwrite(str(img), page)
    assert main(["markers", str(img), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [m["id"] for m in out["markers"]] == [7] and "t" not in out["markers"][0]
    assert main(["markers", str(img), "--dict", "NOPE"]) == 2
    assert "unknown marker dictionary 'NOPE'" in capsys.readouterr().err
    assert main(["markers", str(img), "--detector", "bogus"]) == 2
    assert main(["gestures", "record", str(img), "--label", "../x", "--out", str(tmp_path)]) == 2
    capsys.readouterr()


@pytest.mark.parametrize(
    "option",
    [
        ["watch", "{src}", "--hold", "-1"],
        ["watch", "{src}", "--hold", "nan"],
        ["watch", "{src}", "--timeout", "0"],
        ["gestures", "record", "{src}", "--label", "two", "--out", "{out}", "--timeout", "-2"],
        ["gestures", "record", "{src}", "--label", "two", "--out", "{out}", "--min-frames", "-1"],
        ["gestures", "import", "midair-json", "{src}", "{out}", "--scale", "-1"],
    ],
)
def test_bad_numeric_option_values_exit_2(option: list[str], tmp_path: Path, capsys) -> None:
    import cv2
    import numpy as np

    src = tmp_path / "frames"
    src.mkdir()
    cv2.imwrite(str(src / "0001.png"), np.full((48, 64, 3), 255, np.uint8))
    argv = [a.format(src=src, out=tmp_path / "out") for a in option]
    assert main(argv) == 2
    assert "expected a" in capsys.readouterr().err
